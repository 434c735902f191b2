<?xml version="1.0" encoding="utf-8"?>
<!-- rough-glass: cornell-spheres with its glass sphere turned into a tilted cube of rough glass (a mesh; GGX, alpha 0.2), for timing rough-glass bounces on triangles.
     cornell-spheres: Jensen's Cornell box with a chrome (perfect mirror) and a glass (ior 1.5) sphere, same box and light as cornell-diffuse.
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
        <ref id="white"/>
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

    <bsdf type="conductor" id="mirror">
        <string name="material" value="none"/>
    </bsdf>
    <bsdf type="dielectric" id="glass">
        <float name="int_ior" value="1.5"/>
        <float name="ext_ior" value="1.0"/>
    </bsdf>
    <!-- mirror (chrome) sphere, back left, resting on the floor -->
    <shape type="sphere" id="mirrorsphere">
        <point name="center" x="-0.42" y="0.35" z="-0.35"/>
        <float name="radius" value="0.35"/>
        <ref id="mirror"/>
    </shape>
    <!-- glass sphere, front right, resting on the floor -->
    <shape type="cube" id="glasscube">
        <transform name="to_world">
            <scale value="0.3"/>
            <rotate y="1" angle="35"/>
            <rotate x="1" angle="20"/>
            <translate x="0.42" y="0.4" z="0.3"/>
        </transform>
        <bsdf type="roughdielectric">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.2"/>
            <float name="int_ior" value="1.5"/>
            <rgb name="specular_reflectance" value="1, 0.9, 0.8"/>
            <rgb name="specular_transmittance" value="0.9, 0.95, 1"/>
        </bsdf>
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
