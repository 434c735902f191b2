<scene version="3.0.0">
    <default name="spp" value="4"/>
    <integrator type="photonmapper"> <integer name="global_photons" value="1000"/> </integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"> <lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/> </transform>
        <sampler type="independent"> <integer name="sample_count" value="$spp"/> </sampler>
        <film type="hdrfilm"> <integer name="width" value="8"/> <integer name="height" value="6"/> <rfilter type="box"/> </film>
    </sensor>
    <texture type="checkerboard" id="checks"> <rgb name="color0" value="0.1"/> <rgb name="color1" value="0.8, 0.2, 0.1"/>
        <transform name="to_uv"> <scale x="4" y="4"/> </transform> </texture>
    <bsdf type="twosided" id="floor"> <bsdf type="diffuse"> <ref name="reflectance" id="checks"/> </bsdf> </bsdf>
    <bsdf type="roughconductor" id="metal"> <string name="distribution" value="ggx"/> <float name="alpha_u" value="0.1"/> <float name="alpha_v" value="0.3"/> <string name="material" value="Au"/> </bsdf>
    <bsdf type="blendbsdf" id="blend"> <float name="weight" value="0.3"/>
        <bsdf type="roughplastic"> <float name="alpha" value="0.2"/> <boolean name="nonlinear" value="true"/> </bsdf>
        <bsdf type="dielectric"> <float name="int_ior" value="1.5"/> </bsdf> </bsdf>
    <shape type="rectangle"> <transform name="to_world"> <scale value="3"/> <translate y="-1"/> </transform> <ref id="floor"/> </shape>
    <shape type="sphere"> <point name="center" x="-0.6" y="0" z="0"/> <float name="radius" value="0.5"/> <ref id="metal"/> </shape>
    <shape type="cylinder"> <point name="p0" x="0.6" y="-1" z="0"/> <point name="p1" x="0.6" y="0" z="0"/> <float name="radius" value="0.3"/> <ref id="blend"/> </shape>
    <shape type="disk"> <transform name="to_world"> <rotate x="1" angle="90"/> <translate y="1.5"/> </transform>
        <emitter type="area"> <rgb name="radiance" value="5"/> </emitter> </shape>
    <shape type="cube"> <bsdf type="plastic"/> <transform name="to_world"> <scale value="0.2"/> </transform> </shape>
    <emitter type="spot"> <float name="cutoff_angle" value="30"/> <transform name="to_world"> <lookat origin="0, 2, 2" target="0, 0, 0"/> </transform> </emitter>
    <emitter type="point"> <point name="position" x="0" y="1" z="1"/> <spectrum name="intensity" value="2"/> </emitter>
    <emitter type="directional"> <vector name="direction" x="0" y="-1" z="0"/> </emitter>
    <emitter type="constant"> <rgb name="radiance" value="0.1"/> </emitter>
</scene>
