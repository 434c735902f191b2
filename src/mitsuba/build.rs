//! Stage 2b: instantiate the plugins of the element tree into a [`Scene`].

use super::Loaded;
use super::values::{VALUE_TAGS, parse_value};
use super::xml::Element;
use crate::bsdf::{Bsdf, Diffuse};
use crate::camera::{Camera, FovAxis};
use crate::film::Filter;
use crate::geometry::{Shape, ShapeKind};
use crate::image::{ComponentFormat, Tonemap};
use crate::light::{Area, Light, LightModel};
use crate::math::Rgb;
use crate::props::{Location, Object, Props, SceneError, SceneResult};
use crate::sampler::PixelSampler;
use crate::scene::{FilmSettings, Scene};
use crate::shape;
use crate::texture::Texture;
use std::collections::HashMap;

/// Object tags that the loader knows; the ones foton cannot build yet are refused by name.
const OBJECT_TAGS: [&str; 12] = [
    "bsdf",
    "shape",
    "emitter",
    "sensor",
    "film",
    "sampler",
    "rfilter",
    "integrator",
    "texture",
    "medium",
    "phase",
    "volume",
];

/// A plugin element split into its properties and its nested objects / references.
struct Plugin<'a> {
    props: Props,
    objects: Vec<&'a Element>,
}

fn plugin<'a>(e: &'a Element) -> SceneResult<Plugin<'a>> {
    e.check_attrs(&["type", "id", "name"])?;
    let ty = e.required("type")?;
    let mut props = Props::new(&e.tag, ty, e.loc.clone());
    props.major = e.major;
    let mut objects = Vec::new();
    for c in &e.children {
        if VALUE_TAGS.contains(&c.tag.as_str()) {
            let (name, value) = parse_value(c)?;
            props.insert(&name, value, c.loc.clone())?;
        } else if c.tag == "ref" || OBJECT_TAGS.contains(&c.tag.as_str()) {
            objects.push(c);
        } else {
            return Err(SceneError::new(&c.loc, format!("unknown element <{}>", c.tag)));
        }
    }
    Ok(Plugin { props, objects })
}

fn unexpected(parent: &Props, child: &Element) -> SceneError {
    let what = child.attr("type").map_or(String::new(), |t| format!(" '{t}'"));
    SceneError::new(&child.loc, format!("{} '{}' cannot contain <{}>{what}", parent.class, parent.plugin, child.tag))
}

fn unsupported(e: &Element) -> SceneError {
    let ty = e.attr("type").unwrap_or("?");
    SceneError::new(&e.loc, format!("{} plugin '{ty}' is not supported", e.tag))
}

/// What an `id` names.
#[derive(Clone, Copy, Debug)]
enum Named {
    Bsdf(u32),
    Texture(u32),
    Shape,
    Emitter,
    Other,
}

#[derive(Default)]
struct Builder<'a> {
    ids: HashMap<String, (Named, Location)>,
    bsdfs: Vec<Bsdf>,
    textures: Vec<Texture>,
    shapes: Vec<Shape>,
    lights: Vec<Light>,
    /// `shapegroup`s by id: their shapes (kind, BSDF, flip_normals), for `instance`s to copy.
    groups: HashMap<String, Vec<(ShapeKind, u32, bool)>>,
    /// Area emitters declared at the top level with an id, waiting for a shape to `ref` them.
    pending_area: HashMap<String, &'a Element>,
    default_bsdf: Option<u32>,
    sensor: Option<(Camera, FilmSettings, Sampling)>,
    integrator: Option<Props>,
}

pub(super) fn build_scene(root: &Element) -> SceneResult<Loaded> {
    let mut b = Builder::default();
    for e in &root.children {
        b.register_id(e)?;
        match e.tag.as_str() {
            "integrator" => {
                if b.integrator.is_some() {
                    return Err(SceneError::new(&e.loc, "a scene has one <integrator>"));
                }
                let p = plugin(e)?;
                if let Some(c) = p.objects.first() {
                    return Err(unexpected(&p.props, c));
                }
                b.integrator = Some(p.props);
            }
            "sensor" => {
                if b.sensor.is_some() {
                    return Err(SceneError::new(&e.loc, "foton renders one <sensor> per scene"));
                }
                b.sensor = Some(build_sensor(e)?);
            }
            "bsdf" => {
                let i = b.add_bsdf(e)?;
                if let Some(id) = e.attr("id") {
                    b.ids.insert(id.to_string(), (Named::Bsdf(i), e.loc.clone()));
                }
            }
            "texture" => {
                let t = Builder::texture(e)?;
                b.textures.push(t);
                if let Some(id) = e.attr("id") {
                    b.ids.insert(id.to_string(), (Named::Texture(b.textures.len() as u32 - 1), e.loc.clone()));
                }
            }
            "shape" => b.add_shape(e)?,
            "emitter" => {
                if e.attr("type") == Some("area") {
                    let id = e.attr("id").ok_or_else(|| {
                        SceneError::new(&e.loc, "an area emitter outside a shape needs an id for a shape to <ref>")
                    })?;
                    b.pending_area.insert(id.to_string(), e);
                } else {
                    b.add_light(e)?;
                }
            }
            "ref" => return Err(SceneError::new(&e.loc, "<ref> belongs inside an object, not directly in <scene>")),
            t if OBJECT_TAGS.contains(&t) => return Err(unsupported(e)),
            t => return Err(SceneError::new(&e.loc, format!("unknown element <{t}> in <scene>"))),
        }
    }
    if let Some((id, e)) = b.pending_area.iter().min_by_key(|(_, e)| (e.loc.line, e.loc.col)) {
        return Err(SceneError::new(&e.loc, format!("area emitter '{id}' is not attached to any shape")));
    }
    let (camera, film, sampling) = match b.sensor.take() {
        Some(s) => s,
        None => default_sensor(&root.loc)?,
    };
    let integrator = b.integrator.take().unwrap_or_else(|| Props::new("integrator", "path", root.loc.clone()));
    let scene = Scene::new(b.shapes, b.bsdfs, b.lights, camera, film, sampling);
    if scene.lights.iter().filter(|l| l.is_environment()).count() > 1 {
        return Err(SceneError::new(&root.loc, "foton supports one environment emitter per scene"));
    }
    Ok(Loaded { scene, integrator })
}

impl<'a> Builder<'a> {
    /// Records an element's id; ids of all objects share one namespace.
    fn register_id(&mut self, e: &Element) -> SceneResult<()> {
        let Some(id) = e.attr("id") else { return Ok(()) };
        if let Some((_, loc)) = self.ids.get(id) {
            return Err(SceneError::new(&e.loc, format!("duplicate id '{id}' (first used at {loc})")));
        }
        let kind = match e.tag.as_str() {
            "shape" => Named::Shape,
            "emitter" => Named::Emitter,
            _ => Named::Other,
        };
        self.ids.insert(id.to_string(), (kind, e.loc.clone()));
        Ok(())
    }

    fn add_bsdf(&mut self, e: &Element) -> SceneResult<u32> {
        let bsdf = self.bsdf(e)?;
        self.bsdfs.push(bsdf);
        Ok(self.bsdfs.len() as u32 - 1)
    }

    /// A `<bsdf>` element or a `<ref>` to one: its nested BSDFs are built first and handed
    /// to the plugin in its property bag.
    fn bsdf(&mut self, e: &Element) -> SceneResult<Bsdf> {
        if e.tag == "ref" {
            let i = self.bsdf_ref(e)?;
            return Ok(self.bsdfs[i as usize].clone());
        }
        if e.tag != "bsdf" {
            return Err(SceneError::new(&e.loc, format!("expected a <bsdf>, found <{}>", e.tag)));
        }
        let p = plugin(e)?;
        let mut props = p.props;
        for c in &p.objects {
            let texture = match c.tag.as_str() {
                "texture" => Some(Builder::texture(c)?),
                "ref" => match self.ids.get(c.required("id")?) {
                    Some((Named::Texture(i), _)) => Some(self.textures[*i as usize].clone()),
                    _ => None,
                },
                "bsdf" => None,
                _ => return Err(unexpected(&props, c)),
            };
            let object = match texture {
                // Without a name it is the one texture of a plugin that takes any (`bumpmap`).
                Some(t) => Object::Texture(c.attr("name").unwrap_or("").to_string(), t),
                None => Object::Bsdf(self.bsdf(c)?),
            };
            props.insert_object(object, c.loc.clone());
        }
        Bsdf::from_props(&props)
    }

    /// A `<texture>` element.
    fn texture(e: &Element) -> SceneResult<Texture> {
        let p = plugin(e)?;
        if let Some(c) = p.objects.first() {
            return Err(unexpected(&p.props, c));
        }
        Texture::from_props(&p.props)
    }

    fn bsdf_ref(&self, e: &Element) -> SceneResult<u32> {
        e.check_attrs(&["id", "name"])?;
        let id = e.required("id")?;
        match self.ids.get(id) {
            Some((Named::Bsdf(i), _)) => Ok(*i),
            Some(_) => Err(SceneError::new(&e.loc, format!("'{id}' is not a BSDF"))),
            None => Err(SceneError::new(
                &e.loc,
                format!("unknown id '{id}' (objects must be declared before they are referenced)"),
            )),
        }
    }

    fn default_bsdf(&mut self) -> u32 {
        *self.default_bsdf.get_or_insert_with(|| {
            // Mitsuba's default: diffuse with reflectance 0.5.
            self.bsdfs.push(Bsdf::Diffuse(Diffuse::new(Rgb::splat(0.5))));
            self.bsdfs.len() as u32 - 1
        })
    }

    /// A `shape`: a group of shapes to instance, instances of one, or a shape of its own.
    fn add_shape(&mut self, e: &'a Element) -> SceneResult<()> {
        match e.attr("type") {
            Some("shapegroup") => self.add_group(e),
            Some("instance") => self.add_instance(e),
            _ => self.add_plain_shape(e),
        }
    }

    /// `shapegroup`: shapes (each with its BSDF, no emitters) that only `instance`s place.
    fn add_group(&mut self, e: &'a Element) -> SceneResult<()> {
        let p = plugin(e)?;
        let id = e.required("id")?.to_string();
        let mut members = Vec::new();
        for c in &p.objects {
            if c.tag != "shape" {
                return Err(unexpected(&p.props, c));
            }
            if matches!(c.attr("type"), Some("shapegroup" | "instance")) {
                return Err(SceneError::new(&c.loc, "a shapegroup holds plain shapes, not groups or instances"));
            }
            self.register_id(c)?;
            let (kind, bsdf, flip, emitter) = self.shape_parts(c)?;
            if let Some(em) = emitter {
                return Err(SceneError::new(&em.loc, "shapes in a shapegroup cannot carry emitters"));
            }
            members.push((kind, bsdf, flip));
        }
        if members.is_empty() {
            return Err(SceneError::new(&e.loc, "a shapegroup needs at least one shape"));
        }
        p.props.finish()?;
        self.groups.insert(id, members);
        Ok(())
    }

    /// `instance`: a copy of a `shapegroup`'s shapes moved by `to_world` (the triangles are
    /// copied, so memory grows with the number of instances).
    fn add_instance(&mut self, e: &'a Element) -> SceneResult<()> {
        let p = plugin(e)?;
        let props = &p.props;
        let [r] = p.objects.as_slice() else {
            return Err(SceneError::new(&e.loc, "an instance needs one <ref> to a shapegroup"));
        };
        if r.tag != "ref" {
            return Err(unexpected(props, r));
        }
        let id = r.required("id")?;
        let Some(members) = self.groups.get(id) else {
            return Err(SceneError::new(&r.loc, format!("'{id}' is not a shapegroup declared before this instance")));
        };
        let m = props.get_transform("to_world")?;
        props.finish()?;
        let mut shapes = Vec::with_capacity(members.len());
        for (kind, bsdf, flip) in members {
            let kind = shape::transformed(kind, &m).map_err(|msg| props.error("to_world", msg))?;
            shapes.push(Shape::new(kind, *bsdf, None, *flip));
        }
        self.shapes.extend(shapes);
        Ok(())
    }

    /// A shape of its own, with its BSDF and area emitter.
    fn add_plain_shape(&mut self, e: &'a Element) -> SceneResult<()> {
        let (kind, bsdf, flip_normals, emitter) = self.shape_parts(e)?;
        let light = match emitter {
            Some(em) => {
                let ep = plugin(em)?;
                if ep.props.plugin != "area" {
                    return Err(SceneError::new(
                        &em.loc,
                        format!("a shape can carry an 'area' emitter, not '{}'", ep.props.plugin),
                    ));
                }
                if let Some(c) = ep.objects.first() {
                    return Err(unexpected(&ep.props, c));
                }
                let mut area = Area::from_props(&ep.props)?;
                ep.props.finish()?;
                area.shape = self.shapes.len() as u32;
                self.lights.push(Light::Area(area));
                Some(self.lights.len() as u32 - 1)
            }
            None => None,
        };
        let shape = Shape::new(kind, bsdf, light, flip_normals);
        if light.is_some() && !(shape.area() > 0.0 && shape.area().is_finite()) {
            return Err(SceneError::new(&e.loc, "an emitting shape must have a positive, finite area"));
        }
        self.shapes.push(shape);
        Ok(())
    }

    /// A shape's geometry, BSDF, `flip_normals` and the emitter it carries, if any.
    fn shape_parts(&mut self, e: &'a Element) -> SceneResult<(ShapeKind, u32, bool, Option<&'a Element>)> {
        let p = plugin(e)?;
        let props = &p.props;
        let mut bsdf = None;
        let mut emitter: Option<&Element> = None;
        for c in &p.objects {
            match c.tag.as_str() {
                "bsdf" => {
                    self.register_id(c)?;
                    let i = self.add_bsdf(c)?;
                    if let Some(id) = c.attr("id") {
                        self.ids.insert(id.to_string(), (Named::Bsdf(i), c.loc.clone()));
                    }
                    set_once(&mut bsdf, i, c, "BSDF")?;
                }
                "emitter" => {
                    set_once(&mut emitter, *c, c, "emitter")?;
                }
                "ref" => {
                    let id = c.required("id")?;
                    if let Some(em) = self.pending_area.remove(id) {
                        set_once(&mut emitter, em, c, "emitter")?;
                    } else if matches!(self.ids.get(id), Some((Named::Emitter, _))) {
                        return Err(SceneError::new(&c.loc, format!("emitter '{id}' is already attached to a shape")));
                    } else {
                        let i = self.bsdf_ref(c)?;
                        set_once(&mut bsdf, i, c, "BSDF")?;
                    }
                }
                _ => return Err(unexpected(props, c)),
            }
        }
        let flip_normals = props.get_bool("flip_normals", false)?;
        let kind = shape::from_props(props)?;
        props.finish()?;
        let bsdf = match bsdf {
            Some(b) => b,
            None => self.default_bsdf(),
        };
        Ok((kind, bsdf, flip_normals, emitter))
    }

    fn add_light(&mut self, e: &Element) -> SceneResult<()> {
        let p = plugin(e)?;
        let props = &p.props;
        if let Some(c) = p.objects.first() {
            return Err(unexpected(props, c));
        }
        if props.plugin == "area" {
            return Err(SceneError::new(
                &e.loc,
                "an 'area' emitter must be attached to a shape (inside it, or by <ref>)",
            ));
        }
        let light = Light::from_props(props)?;
        self.lights.push(light);
        Ok(())
    }
}

fn set_once<T>(slot: &mut Option<T>, v: T, e: &Element, what: &str) -> SceneResult<()> {
    if slot.is_some() {
        return Err(SceneError::new(&e.loc, format!("a shape can have one {what}")));
    }
    *slot = Some(v);
    Ok(())
}

fn default_sensor(loc: &Location) -> SceneResult<(Camera, FilmSettings, Sampling)> {
    let e = Element {
        tag: "sensor".into(),
        attrs: vec![("type".into(), "perspective".into())],
        children: vec![],
        loc: loc.clone(),
        dir: Default::default(),
        major: 3,
    };
    build_sensor_with_fov(&e, Some(39.3077))
}

fn build_sensor(e: &Element) -> SceneResult<(Camera, FilmSettings, Sampling)> {
    build_sensor_with_fov(e, None)
}

fn build_sensor_with_fov(e: &Element, default_fov: Option<f32>) -> SceneResult<(Camera, FilmSettings, Sampling)> {
    let p = plugin(e)?;
    let props = &p.props;
    if props.plugin != "perspective" {
        return Err(unsupported(e));
    }
    let (mut film, mut sampler) = (None, None);
    for c in &p.objects {
        match c.tag.as_str() {
            "film" => set_once(&mut film, build_film(c)?, c, "film")
                .map_err(|_| SceneError::new(&c.loc, "a sensor has one <film>"))?,
            "sampler" => {
                set_once(&mut sampler, build_sampler(c)?, c, "sampler")
                    .map_err(|_| SceneError::new(&c.loc, "a sensor has one <sampler>"))?;
            }
            _ => return Err(unexpected(props, c)),
        }
    }
    let film = match film {
        Some(f) => f,
        None => FilmSettings {
            width: 768,
            height: 576,
            filter: Filter::Gaussian { stddev: 0.5 },
            component_format: ComponentFormat::Float32,
            file_extension: "exr",
            ldr: None,
        },
    };
    // Mitsuba's default: `independent` with 4 samples.
    let sampling = sampler.unwrap_or((4, 0, PixelSampler::Independent));
    let fov = match default_fov {
        Some(f) => f,
        None => props.get_float_required("fov")?,
    };
    if !(fov > 0.0 && fov < 180.0) {
        return Err(props.invalid("fov", format!("must lie in (0, 180) degrees, not {fov}")));
    }
    let axis = match props.get_string("fov_axis", "x")?.as_str() {
        "x" => FovAxis::X,
        "y" => FovAxis::Y,
        "diagonal" => FovAxis::Diagonal,
        "smaller" => FovAxis::Smaller,
        "larger" => FovAxis::Larger,
        other => {
            return Err(
                props.error("fov_axis", format!("unknown fov_axis '{other}' (x, y, diagonal, smaller, larger)"))
            );
        }
    };
    let near = props.get_float("near_clip", 0.01)?;
    let far = props.get_float("far_clip", 10_000.0)?;
    if !(near > 0.0 && far > near) {
        return Err(props.error("near_clip", format!("need 0 < near_clip < far_clip, not {near} and {far}")));
    }
    let focus = props.get_float("focus_distance", far)?;
    if focus.is_nan() || focus <= 0.0 {
        return Err(props.invalid("focus_distance", "must be positive"));
    }
    let to_world = props.get_transform("to_world")?;
    props.finish()?;
    let camera = Camera::new(to_world, fov, axis, near, far, film.width, film.height);
    Ok((camera, film, sampling))
}

/// The largest image side foton accepts, and the largest pixel count.
const MAX_SIDE: i64 = 1 << 16;
const MAX_PIXELS: i64 = 1 << 26;

/// `hdrfilm`, and Mitsuba 0.6's `ldrfilm` (8-bit PNG or JPEG through a gamma curve).
fn build_film(e: &Element) -> SceneResult<FilmSettings> {
    let p = plugin(e)?;
    let props = &p.props;
    let ldr = match props.plugin.as_str() {
        "hdrfilm" => false,
        "ldrfilm" => true,
        _ => return Err(unsupported(e)),
    };
    let width = props.get_int("width", 768)?;
    let height = props.get_int("height", 576)?;
    for (n, v) in [("width", width), ("height", height)] {
        if !(1..=MAX_SIDE).contains(&v) {
            return Err(props.invalid(n, format!("must lie in [1, {MAX_SIDE}], not {v}")));
        }
    }
    if width * height > MAX_PIXELS {
        return Err(
            props.error("width", format!("{width} × {height} pixels is more than the {MAX_PIXELS} foton accepts"))
        );
    }
    match props.get_string("pixel_format", "rgb")?.as_str() {
        "rgb" => {}
        other => {
            return Err(props.error("pixel_format", format!("pixel_format '{other}' is not supported (only 'rgb')")));
        }
    }
    let (component_format, file_extension, tonemap) = if ldr {
        let ext = match props.get_string("file_format", "png")?.as_str() {
            "png" => "png",
            "jpeg" | "jpg" => "jpg",
            other => return Err(props.error("file_format", format!("unsupported file_format '{other}' (png, jpeg)"))),
        };
        match props.get_string("tonemap_method", "gamma")?.as_str() {
            "gamma" => {}
            other => {
                return Err(props.error("tonemap_method", format!("tonemap_method '{other}' is not supported (gamma)")));
            }
        }
        // γ = −1 (the default) is the sRGB curve.
        let gamma = props.get_float("gamma", -1.0)?;
        let gamma = if gamma == -1.0 {
            None
        } else if gamma > 0.0 && gamma.is_finite() {
            Some(gamma)
        } else {
            return Err(props.invalid("gamma", format!("must be positive or −1 (sRGB), not {gamma}")));
        };
        let exposure = props.get_float("exposure", 0.0)?;
        if !exposure.is_finite() {
            return Err(props.invalid("exposure", "must be finite"));
        }
        // Mitsuba 0.6 draws its banner by default; foton draws none, and has no other edges.
        for (name, default) in [("banner", true), ("high_quality_edges", false)] {
            if props.has(name) && props.get_bool(name, default)? {
                return Err(props.invalid(name, "is not drawn by foton (set it to false)"));
            }
        }
        (ComponentFormat::Float32, ext, Some(Tonemap { gamma, exposure }))
    } else {
        let component_format = match props.get_string("component_format", "float32")?.as_str() {
            "float32" => ComponentFormat::Float32,
            "float16" => ComponentFormat::Float16,
            other => {
                return Err(
                    props.error("component_format", format!("unknown component_format '{other}' (float16, float32)"))
                );
            }
        };
        let ext = match props.get_string("file_format", "openexr")?.as_str() {
            "openexr" | "exr" => "exr",
            "pfm" => "pfm",
            other => {
                return Err(props.error("file_format", format!("unsupported file_format '{other}' (openexr, pfm)")));
            }
        };
        (component_format, ext, None)
    };
    let mut filter = Filter::Gaussian { stddev: 0.5 };
    for c in &p.objects {
        if c.tag != "rfilter" {
            return Err(unexpected(props, c));
        }
        let fp = plugin(c)?;
        if let Some(x) = fp.objects.first() {
            return Err(unexpected(&fp.props, x));
        }
        filter = match fp.props.plugin.as_str() {
            "box" => Filter::Box,
            "tent" => Filter::Tent { radius: positive(&fp.props, "radius", 1.0)? },
            "gaussian" => Filter::Gaussian { stddev: positive(&fp.props, "stddev", 0.5)? },
            _ => return Err(unsupported(c)),
        };
        fp.props.finish()?;
    }
    props.finish()?;
    Ok(FilmSettings {
        width: width as u32,
        height: height as u32,
        filter,
        component_format,
        file_extension,
        ldr: tonemap,
    })
}

fn positive(props: &Props, name: &str, default: f32) -> SceneResult<f32> {
    let v = props.get_float(name, default)?;
    if v > 0.0 && v <= 64.0 { Ok(v) } else { Err(props.invalid(name, format!("must lie in (0, 64], not {v}"))) }
}

/// Samples per pixel, seed, and where samples fall in their pixels (`crate::sampler`).
type Sampling = (u32, u64, PixelSampler);

fn build_sampler(e: &Element) -> SceneResult<Sampling> {
    let p = plugin(e)?;
    let props = &p.props;
    let Some(kind) = PixelSampler::from_name(&props.plugin) else { return Err(unsupported(e)) };
    if let Some(c) = p.objects.first() {
        return Err(unexpected(props, c));
    }
    let spp = props.get_int("sample_count", 4)?;
    if !(1..=(1 << 24)).contains(&spp) {
        return Err(props.invalid("sample_count", format!("must lie in [1, 16777216], not {spp}")));
    }
    let seed = props.get_int("seed", 0)?;
    if seed < 0 {
        return Err(props.invalid("seed", "must not be negative"));
    }
    props.finish()?;
    Ok((spp as u32, seed as u64, kind))
}
