//! Stage 2b: instantiate the plugins of the element tree into a [`Scene`].

use super::Loaded;
use super::values::{VALUE_TAGS, parse_value};
use super::xml::Element;
use crate::bsdf::{Bsdf, Diffuse};
use crate::camera::Sensor;
use crate::film::{FilmSettings, Filter};
use crate::geometry::{Shape, ShapeKind};
use crate::light::{Area, Light, LightModel};
use crate::math::Rgb;
use crate::props::{Location, Object, Props, SceneError, SceneResult};
use crate::sampler::SamplerSettings;
use crate::scene::Scene;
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
    sensor: Option<Sensor>,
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
                b.sensor = Some(Sensor::from_props(&sensor_part(e)?)?);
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
    let sensor = match b.sensor.take() {
        Some(s) => s,
        None => Sensor::default_sensor(&Props::new("sensor", "perspective", root.loc.clone()))?,
    };
    let integrator = b.integrator.take().unwrap_or_else(|| Props::new("integrator", "path", root.loc.clone()));
    let scene = Scene::new(b.shapes, b.bsdfs, b.lights, sensor.camera, sensor.film, sensor.sampler);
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

    /// An emitter that is not attached to a shape (area emitters wait for their shape).
    fn add_light(&mut self, e: &Element) -> SceneResult<()> {
        let p = plugin(e)?;
        let props = &p.props;
        if let Some(c) = p.objects.first() {
            return Err(unexpected(props, c));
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

/// A `<sensor>`, `<film>`, `<sampler>` or `<rfilter>` element's properties, with the film,
/// sampler and filter nested in it already built.
fn sensor_part(e: &Element) -> SceneResult<Props> {
    let p = plugin(e)?;
    let mut props = p.props;
    for c in &p.objects {
        let object = match c.tag.as_str() {
            "film" => Object::Film(FilmSettings::from_props(&sensor_part(c)?)?),
            "sampler" => Object::Sampler(SamplerSettings::from_props(&sensor_part(c)?)?),
            "rfilter" => Object::Filter(Filter::from_props(&sensor_part(c)?)?),
            _ => return Err(unexpected(&props, c)),
        };
        props.insert_object(object, c.loc.clone());
    }
    Ok(props)
}
