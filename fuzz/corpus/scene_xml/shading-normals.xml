<?xml version="1.0" encoding="utf-8"?>
<!-- shading-normals: a grey floor whose vertex normals are tilted 35 degrees from its geometric
     normal (+y), lit by a point light, inside a black box that absorbs everything the floor
     reflects. tests/photonmapper.rs uses it to check the shading-normal correction of photon
     tracing (Veach 1997, eq. 5.19) against its closed form. -->
<scene version="3.0.0">
    <integrator type="photonmapper"/>
    <sensor type="perspective">
        <float name="fov" value="60"/>
        <transform name="to_world">
            <lookat origin="0, 1.5, 1.9" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="64"/>
            <integer name="height" value="64"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="obj">
        <string name="filename" value="floor.obj"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.5"/>
        </bsdf>
    </shape>
    <!-- the black box: [-2, 2]^3 -->
    <shape type="cube">
        <transform name="to_world">
            <scale value="2"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0"/>
        </bsdf>
    </shape>
    <emitter type="point">
        <point name="position" x="-0.3" y="0.8" z="0.2"/>
        <rgb name="intensity" value="1"/>
    </emitter>
</scene>
