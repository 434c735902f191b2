<scene version="0.6.0">
    <integrator type="path"> <integer name="maxDepth" value="8"/> </integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="toWorld"> <lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/> </transform>
        <sampler type="stratified"> <integer name="sampleCount" value="9"/> </sampler>
        <film type="ldrfilm"> <integer name="width" value="8"/> <integer name="height" value="6"/>
            <float name="gamma" value="2.2"/> <float name="exposure" value="0.5"/> <boolean name="banner" value="false"/> </film>
    </sensor>
    <bsdf type="mixturebsdf" id="mix"> <string name="weights" value="0.3, 0.5"/>
        <bsdf type="roughdielectric"> <string name="distribution" value="ggx"/> <float name="alphaU" value="0.1"/> <float name="alphaV" value="0.3"/> </bsdf>
        <bsdf type="mask"> <float name="opacity" value="0.4"/> <bsdf type="diffuse"/> </bsdf> </bsdf>
    <shape type="sphere"> <float name="radius" value="0.5"/> <ref id="mix"/> </shape>
    <shape type="rectangle"> <transform name="toWorld"> <rotate x="1" angle="90"/> <translate y="1.5"/> </transform>
        <emitter type="area"> <rgb name="radiance" value="5"/> </emitter> </shape>
</scene>
