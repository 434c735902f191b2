<?xml version="1.0" encoding="utf-8"?>
<!-- anisotropic-metal: an aluminium sphere (GGX, alpha_u 0.05 along dp/du, the sphere's
     longitude, alpha_v 0.4) on a gold floor (Beckmann, alpha_u 0.4 along x, alpha_v 0.05),
     under a small square light and a dim constant environment. -->
<scene version="3.0.0">
    <integrator type="path"/>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 2.6, 3.2" target="0, -0.4, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="64"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="96"/>
            <integer name="height" value="96"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="sphere">
        <bsdf type="roughconductor">
            <string name="material" value="Al"/>
            <string name="distribution" value="ggx"/>
            <float name="alpha_u" value="0.05"/>
            <float name="alpha_v" value="0.4"/>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="6"/><rotate x="1" angle="-90"/><translate y="-1"/></transform>
        <bsdf type="roughconductor">
            <string name="material" value="Au"/>
            <float name="alpha_u" value="0.4"/>
            <float name="alpha_v" value="0.05"/>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="0.4"/><rotate x="1" angle="90"/><translate x="1.2" y="2.5" z="0.8"/></transform>
        <emitter type="area"><rgb name="radiance" value="25"/></emitter>
    </shape>
    <emitter type="constant"><rgb name="radiance" value="0.15"/></emitter>
</scene>
