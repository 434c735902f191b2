<?xml version="1.0" encoding="utf-8"?>
<!-- cornell-bumpy: the box of cornell-spheres with bump- and normal-mapped surfaces: a floor and a diffuse sphere (back left) under the height field height.png (0.5 + 0.5 sin(16 pi u) sin(8 pi v), 8-bit), and a rough plastic sphere (front right) under the normal map normals.png (n ~ (0.5 sin(12 pi u), 0.5 cos(6 pi v), 1)).
     Box interior: x in [-1,1] (red wall at x=-1, green at x=+1), y in [0,2] (floor y=0, ceiling y=2),
     z in [-1,1] (back wall z=-1, front open). Units arbitrary (metres). -->
<scene version="3.0.0">
    <integrator type="path">
        <integer name="max_depth" value="16"/>
        <integer name="rr_depth" value="5"/>
    </integrator>

    <sensor type="perspective">
        <string name="fov_axis" value="x"/>
        <float name="fov" value="39.3077"/>
        <float name="near_clip" value="0.01"/>
        <float name="far_clip" value="100"/>
        <transform name="to_world">
            <lookat origin="0, 1, 3.9" target="0, 1, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="ldsampler">
            <integer name="sample_count" value="64"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="128"/>
            <integer name="height" value="128"/>
            <string name="pixel_format" value="rgb"/>
            <string name="component_format" value="float32"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <bsdf type="diffuse" id="white">
        <rgb name="reflectance" value="0.75, 0.75, 0.75"/>
    </bsdf>
    <bsdf type="diffuse" id="red">
        <rgb name="reflectance" value="0.75, 0.15, 0.15"/>
    </bsdf>
    <bsdf type="diffuse" id="green">
        <rgb name="reflectance" value="0.15, 0.75, 0.15"/>
    </bsdf>
    <bsdf type="diffuse" id="black">
        <rgb name="reflectance" value="0, 0, 0"/>
    </bsdf>

    <texture type="bitmap" id="height">
        <string name="filename" value="height.png"/>
        <boolean name="raw" value="true"/>
    </texture>

    <!-- rectangle = [-1,1]^2 in the local xy plane, normal +z; transforms apply in the order written -->
    <!-- floor y=0, normal +y -->
    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="bumpmap">
            <ref name="height" id="height"/>
            <float name="scale" value="0.02"/>
            <ref id="white"/>
        </bsdf>
    </shape>
    <!-- ceiling y=2, normal -y -->
    <shape type="rectangle" id="ceiling">
        <transform name="to_world">
            <rotate x="1" angle="90"/>
            <translate x="0" y="2" z="0"/>
        </transform>
        <ref id="white"/>
    </shape>
    <!-- back wall z=-1, normal +z -->
    <shape type="rectangle" id="back">
        <transform name="to_world">
            <translate x="0" y="1" z="-1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <!-- left wall x=-1, normal +x, red -->
    <shape type="rectangle" id="left">
        <transform name="to_world">
            <rotate y="1" angle="90"/>
            <translate x="-1" y="1" z="0"/>
        </transform>
        <ref id="red"/>
    </shape>
    <!-- right wall x=+1, normal -x, green -->
    <shape type="rectangle" id="right">
        <transform name="to_world">
            <rotate y="1" angle="-90"/>
            <translate x="1" y="1" z="0"/>
        </transform>
        <ref id="green"/>
    </shape>

    <bsdf type="bumpmap" id="bumpy">
        <ref name="height" id="height"/>
        <float name="scale" value="0.05"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.8, 0.7, 0.3"/>
        </bsdf>
    </bsdf>
    <bsdf type="normalmap" id="dented">
        <texture type="bitmap" name="normalmap">
            <string name="filename" value="normals.png"/>
            <boolean name="raw" value="true"/>
        </texture>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.15"/>
            <rgb name="diffuse_reflectance" value="0.2, 0.3, 0.7"/>
        </bsdf>
    </bsdf>
    <!-- bump-mapped diffuse sphere, back left, resting on the floor -->
    <shape type="sphere" id="bumpysphere">
        <point name="center" x="-0.42" y="0.35" z="-0.35"/>
        <float name="radius" value="0.35"/>
        <ref id="bumpy"/>
    </shape>
    <!-- normal-mapped rough plastic sphere, front right, resting on the floor -->
    <shape type="sphere" id="dentedsphere">
        <point name="center" x="0.42" y="0.35" z="0.3"/>
        <float name="radius" value="0.35"/>
        <ref id="dented"/>
    </shape>

    <!-- area light: 0.5 x 0.5 square at y=1.98, facing down (-y). radiance 20 => power = pi*20*0.25 = 15.708 W -->
    <shape type="rectangle" id="light">
        <transform name="to_world">
            <scale x="0.25" y="0.25" z="1"/>
            <rotate x="1" angle="90"/>
            <translate x="0" y="1.98" z="0"/>
        </transform>
        <ref id="black"/>
        <emitter type="area">
            <rgb name="radiance" value="20, 20, 20"/>
        </emitter>
    </shape>
</scene>
