<?xml version="1.0" encoding="utf-8"?>
<!-- rough-metal: cornell-diffuse with rough conductors (the boxes, the back wall), plastics (the floor, the left wall) and rough plastics (the right wall, the ceiling), as tests/suite/packets.rs writes it, for timing the lanes' glossy BSDFs.
cornell-diffuse: classic Cornell box, two diffuse boxes, small rectangular area light under the ceiling.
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
            <integer name="width" value="256"/>
            <integer name="height" value="256"/>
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

    <!-- rectangle = [-1,1]^2 in the local xy plane, normal +z; transforms apply in the order written -->
    <!-- floor y=0, normal +y -->
    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="twosided"><bsdf type="plastic">
            <texture type="checkerboard" name="diffuse_reflectance">
                <rgb name="color0" value="0.7, 0.7, 0.65"/><rgb name="color1" value="0.2, 0.3, 0.4"/>
            </texture>
        </bsdf></bsdf><boolean name="flip_normals" value="true"/>
    </shape>
    <!-- ceiling y=2, normal -y -->
    <shape type="rectangle" id="ceiling">
        <transform name="to_world">
            <rotate x="1" angle="90"/>
            <translate x="0" y="2" z="0"/>
        </transform>
        <bsdf type="twosided"><bsdf type="roughplastic">
            <string name="distribution" value="ggx"/><float name="alpha" value="0.1"/>
            <rgb name="diffuse_reflectance" value="0.7"/><float name="int_ior" value="1.6"/>
        </bsdf></bsdf><boolean name="flip_normals" value="true"/>
    </shape>
    <!-- back wall z=-1, normal +z -->
    <shape type="rectangle" id="back">
        <transform name="to_world">
            <translate x="0" y="1" z="-1"/>
        </transform>
        <bsdf type="twosided"><bsdf type="roughconductor">
            <string name="distribution" value="ggx"/><float name="alpha" value="0.02"/>
        </bsdf></bsdf><boolean name="flip_normals" value="true"/>
    </shape>
    <!-- left wall x=-1, normal +x, red -->
    <shape type="rectangle" id="left">
        <transform name="to_world">
            <rotate y="1" angle="90"/>
            <translate x="-1" y="1" z="0"/>
        </transform>
        <bsdf type="plastic">
            <rgb name="diffuse_reflectance" value="0.8, 0.1, 0.1"/><float name="int_ior" value="1.9"/>
            <boolean name="nonlinear" value="true"/>
        </bsdf>
    </shape>
    <!-- right wall x=+1, normal -x, green -->
    <shape type="rectangle" id="right">
        <transform name="to_world">
            <rotate y="1" angle="-90"/>
            <translate x="1" y="1" z="0"/>
        </transform>
        <bsdf type="roughplastic">
            <float name="alpha" value="0.2"/>
            <texture type="checkerboard" name="diffuse_reflectance">
                <rgb name="color0" value="0.1, 0.6, 0.1"/><rgb name="color1" value="0.6, 0.6, 0.5"/>
            </texture>
        </bsdf>
    </shape>

    <!-- short box: 0.6 x 0.6 x 0.6, front right, rotated -18 deg about y -->
    <shape type="cube" id="shortbox">
        <transform name="to_world">
            <scale x="0.3" y="0.3" z="0.3"/>
            <rotate y="1" angle="-18"/>
            <translate x="0.38" y="0.3" z="0.38"/>
        </transform>
        <bsdf type="roughconductor">
            <string name="distribution" value="ggx"/>
            <texture type="checkerboard" name="alpha">
                <rgb name="color0" value="0.3"/><rgb name="color1" value="0.08"/>
            </texture>
            <rgb name="eta" value="0.2, 0.9, 1.1"/><rgb name="k" value="3.9, 2.4, 2.1"/>
            <texture type="checkerboard" name="specular_reflectance">
                <rgb name="color0" value="0.9, 0.8, 0.7"/><rgb name="color1" value="0.5, 0.6, 0.9"/>
            </texture>
        </bsdf>
    </shape>
    <!-- tall box: 0.6 x 1.2 x 0.6, back left, rotated +18 deg about y -->
    <shape type="cube" id="tallbox">
        <transform name="to_world">
            <scale x="0.3" y="0.6" z="0.3"/>
            <rotate y="1" angle="18"/>
            <translate x="-0.38" y="0.6" z="-0.38"/>
        </transform>
        <bsdf type="twosided"><bsdf type="roughconductor">
            <float name="alpha" value="0.15"/><string name="material" value="Au"/>
        </bsdf></bsdf>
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
