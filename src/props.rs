//! A typed property bag with source locations: what a scene file says about one plugin.
//!
//! The loader fills it; the plugin's constructor takes what it needs with the `get_*` methods
//! and then calls [`Props::finish`], which reports every property that nobody asked for
//! (Mitsuba's unqueried-property check, pbrt's `ReportUnused`). A getter given the wrong type
//! is an error naming the property's own file:line:col.

use crate::bsdf::Bsdf;
use crate::film::{FilmSettings, Filter};
use crate::math::{Mat4, Rgb, Vec3};
use crate::sampler::SamplerSettings;
use crate::spectrum::{SpectrumUse, constant_spectrum_to_rgb, spectrum_to_rgb};
use crate::texture::{Param, Texture};
use std::cell::Cell;
use std::fmt;
use std::path::PathBuf;
use std::sync::Arc;

/// A position in a scene file (1-based line and column).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// The file.
    pub file: Arc<PathBuf>,
    /// Line, from 1.
    pub line: u32,
    /// Column, from 1.
    pub col: u32,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file.display(), self.line, self.col)
    }
}

/// An error in a scene description, at a location.
#[derive(Clone, Debug, thiserror::Error)]
#[error("{loc}: {message}")]
pub struct SceneError {
    /// Where.
    pub loc: Location,
    /// What.
    pub message: String,
}

impl SceneError {
    /// An error at `loc`.
    #[must_use]
    pub fn new(loc: &Location, message: impl Into<String>) -> SceneError {
        SceneError { loc: loc.clone(), message: message.into() }
    }
}

/// Result with a [`SceneError`].
pub type SceneResult<T> = Result<T, SceneError>;

/// A spectrum as written in the file, before conversion to RGB.
#[derive(Clone, Debug, PartialEq)]
pub enum SpectrumValue {
    /// `value="0.5"`.
    Constant(f32),
    /// `value="400:0.1, 500:0.2"` (wavelengths in nm, increasing).
    List(Vec<f32>, Vec<f32>),
}

/// A property value.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// `<integer>`.
    Integer(i64),
    /// `<float>`.
    Float(f64),
    /// `<boolean>`.
    Boolean(bool),
    /// `<string>`.
    String(String),
    /// `<rgb>`.
    Rgb(Rgb),
    /// `<spectrum>`.
    Spectrum(SpectrumValue),
    /// `<point>`.
    Point(Vec3),
    /// `<vector>`.
    Vector(Vec3),
    /// `<transform>`.
    Transform(Mat4),
}

impl Value {
    /// The XML tag of this kind of value.
    #[must_use]
    pub fn type_name(&self) -> &'static str {
        match self {
            Value::Integer(_) => "integer",
            Value::Float(_) => "float",
            Value::Boolean(_) => "boolean",
            Value::String(_) => "string",
            Value::Rgb(_) => "rgb",
            Value::Spectrum(_) => "spectrum",
            Value::Point(_) => "point",
            Value::Vector(_) => "vector",
            Value::Transform(_) => "transform",
        }
    }

    /// The value in a few characters, for reports such as `foton info`.
    #[must_use]
    pub fn short(&self) -> String {
        let v3 = |v: &Vec3| format!("({}, {}, {})", v.x, v.y, v.z);
        match self {
            Value::Integer(i) => i.to_string(),
            Value::Float(x) => x.to_string(),
            Value::Boolean(b) => b.to_string(),
            Value::String(s) => format!("\"{s}\""),
            Value::Rgb(c) => format!("rgb ({}, {}, {})", c.r, c.g, c.b),
            Value::Spectrum(SpectrumValue::Constant(v)) => format!("spectrum {v}"),
            Value::Spectrum(SpectrumValue::List(w, _)) => format!("spectrum of {} wavelengths", w.len()),
            Value::Point(p) => v3(p),
            Value::Vector(v) => v3(v),
            Value::Transform(_) => "transform".to_string(),
        }
    }
}

#[derive(Clone, Debug)]
struct Entry {
    name: String,
    value: Value,
    loc: Location,
    used: Cell<bool>,
}

/// An object nested in a plugin and already built by the loader: the plugin reads it from
/// the bag as it reads its values (Mitsuba's `Properties::objects`).
#[derive(Clone, Debug)]
pub enum Object {
    /// A nested `<bsdf>` or a `<ref>` to one.
    Bsdf(Bsdf),
    /// A `<texture>` (or a `<ref>` to one) standing for the parameter of its `name`.
    Texture(String, Texture),
    /// A sensor's `<film>`.
    Film(FilmSettings),
    /// A sensor's `<sampler>`.
    Sampler(SamplerSettings),
    /// A film's `<rfilter>`.
    Filter(Filter),
}

impl Object {
    /// The XML tag of this kind of object.
    #[must_use]
    pub fn tag(&self) -> &'static str {
        match self {
            Object::Bsdf(_) => "bsdf",
            Object::Texture(..) => "texture",
            Object::Film(_) => "film",
            Object::Sampler(_) => "sampler",
            Object::Filter(_) => "rfilter",
        }
    }
}

#[derive(Clone, Debug)]
struct ObjectEntry {
    object: Object,
    loc: Location,
    used: Cell<bool>,
}

/// The properties of one plugin instance, e.g. `<bsdf type="diffuse">`.
#[derive(Clone, Debug)]
pub struct Props {
    /// Object class: "bsdf", "shape", "integrator", ...
    pub class: String,
    /// Plugin type: "diffuse", "path", ...
    pub plugin: String,
    /// Where the plugin was declared.
    pub loc: Location,
    /// The major version of the scene file that declares it (0 for Mitsuba 0.x): where a
    /// default changed between Mitsuba versions, the plugin gives the file's.
    pub major: u32,
    entries: Vec<Entry>,
    objects: Vec<ObjectEntry>,
}

impl Props {
    /// An empty bag for `<class type="plugin">` at `loc`.
    #[must_use]
    pub fn new(class: &str, plugin: &str, loc: Location) -> Props {
        Props { class: class.into(), plugin: plugin.into(), loc, major: 3, entries: Vec::new(), objects: Vec::new() }
    }

    /// An empty bag for another plugin of the same class, at the same place of a file of the
    /// same version (`--integrator NAME` in place of the file's integrator).
    #[must_use]
    pub fn empty_like(&self, plugin: &str) -> Props {
        Props { major: self.major, ..Props::new(&self.class, plugin, self.loc.clone()) }
    }

    /// Adds a property; a second one with the same name is an error.
    pub fn insert(&mut self, name: &str, value: Value, loc: Location) -> SceneResult<()> {
        if let Some(e) = self.entries.iter().find(|e| e.name == name) {
            return Err(SceneError::new(&loc, format!("property '{name}' is already set at {}", e.loc)));
        }
        self.entries.push(Entry { name: name.into(), value, loc, used: Cell::new(false) });
        Ok(())
    }

    /// Adds a nested object, after those added before it.
    pub fn insert_object(&mut self, object: Object, loc: Location) {
        self.objects.push(ObjectEntry { object, loc, used: Cell::new(false) });
    }

    /// Sets a property, replacing any value it had (the command line's `-p`).
    pub fn set(&mut self, name: &str, value: Value, loc: Location) {
        self.entries.retain(|e| e.name != name);
        self.entries.push(Entry { name: name.into(), value, loc, used: Cell::new(false) });
    }

    fn take(&self, name: &str) -> Option<&Entry> {
        let e = self.entries.iter().find(|e| e.name == name)?;
        e.used.set(true);
        Some(e)
    }

    fn wrong_type(&self, e: &Entry, expected: &str) -> SceneError {
        SceneError::new(
            &e.loc,
            format!(
                "property '{}' of {} '{}' must be {expected}, not {}",
                e.name,
                self.class,
                self.plugin,
                e.value.type_name()
            ),
        )
    }

    /// True when the property is given (does not mark it used).
    #[must_use]
    pub fn has(&self, name: &str) -> bool {
        self.entries.iter().any(|e| e.name == name)
    }

    /// The name a property is written with: `snake` (Mitsuba 3, and 0.x files after their
    /// upgrade) or Mitsuba 0.6's `camel`, which its integrators' names keep in any file; both
    /// at once is an error.
    pub fn either<'a>(&self, snake: &'a str, camel: &'a str) -> SceneResult<&'a str> {
        if self.has(snake) && self.has(camel) {
            return Err(self.error(camel, format!("'{camel}' and '{snake}' are the same parameter; give one")));
        }
        Ok(if self.has(camel) { camel } else { snake })
    }

    /// The integer `snake` or `camel` ([`Props::either`]), `default` if absent, refused outside
    /// `min..=max`.
    pub fn get_count(&self, (snake, camel): (&str, &str), default: i64, min: i64, max: i64) -> SceneResult<i64> {
        let name = self.either(snake, camel)?;
        let v = self.get_int(name, default)?;
        if v < min || v > max {
            return Err(self.invalid(name, format!("must be between {min} and {max}, not {v}")));
        }
        Ok(v)
    }

    /// True when the property is given as a value or a texture (marks nothing used).
    #[must_use]
    pub fn given(&self, name: &str) -> bool {
        self.has(name) || self.objects.iter().any(|o| matches!(&o.object, Object::Texture(n, _) if n == name))
    }

    /// True for plugins declared in a Mitsuba 0.x file.
    #[must_use]
    pub fn is_v0(&self) -> bool {
        self.major < 2
    }

    /// True when the property is given as a string (does not mark it used).
    #[must_use]
    pub fn is_string(&self, name: &str) -> bool {
        self.entries.iter().any(|e| e.name == name && matches!(e.value, Value::String(_)))
    }

    /// Location of a property, or of the plugin when it is absent.
    #[must_use]
    pub fn loc_of(&self, name: &str) -> &Location {
        self.entries.iter().find(|e| e.name == name).map_or(&self.loc, |e| &e.loc)
    }

    /// An error about property `name` (at its location).
    #[must_use]
    pub fn error(&self, name: &str, message: impl fmt::Display) -> SceneError {
        SceneError::new(self.loc_of(name), format!("{} '{}': {message}", self.class, self.plugin))
    }

    /// An error about the value of property `name`, naming it: "… 'name' must be …".
    pub fn invalid(&self, name: &str, message: impl fmt::Display) -> SceneError {
        self.error(name, format!("'{name}' {message}"))
    }

    /// An integer (`<integer>`).
    pub fn get_int(&self, name: &str, default: i64) -> SceneResult<i64> {
        match self.take(name) {
            None => Ok(default),
            Some(Entry { value: Value::Integer(v), .. }) => Ok(*v),
            Some(e) => Err(self.wrong_type(e, "an integer")),
        }
    }

    /// A float (`<float>`, or an `<integer>`).
    pub fn get_float(&self, name: &str, default: f32) -> SceneResult<f32> {
        match self.take(name) {
            None => Ok(default),
            Some(Entry { value: Value::Float(v), .. }) => Ok(*v as f32),
            Some(Entry { value: Value::Integer(v), .. }) => Ok(*v as f32),
            Some(e) => Err(self.wrong_type(e, "a float")),
        }
    }

    /// A float that must be given.
    pub fn get_float_required(&self, name: &str) -> SceneResult<f32> {
        if !self.has(name) {
            return Err(SceneError::new(
                &self.loc,
                format!("{} '{}' needs the float '{name}'", self.class, self.plugin),
            ));
        }
        self.get_float(name, 0.0)
    }

    /// A boolean.
    pub fn get_bool(&self, name: &str, default: bool) -> SceneResult<bool> {
        match self.take(name) {
            None => Ok(default),
            Some(Entry { value: Value::Boolean(v), .. }) => Ok(*v),
            Some(e) => Err(self.wrong_type(e, "a boolean")),
        }
    }

    /// A string.
    pub fn get_string(&self, name: &str, default: &str) -> SceneResult<String> {
        match self.take(name) {
            None => Ok(default.into()),
            Some(Entry { value: Value::String(v), .. }) => Ok(v.clone()),
            Some(e) => Err(self.wrong_type(e, "a string")),
        }
    }

    /// A point (`<point>`; `<vector>` is refused).
    pub fn get_point(&self, name: &str, default: Vec3) -> SceneResult<Vec3> {
        match self.take(name) {
            None => Ok(default),
            Some(Entry { value: Value::Point(v), .. }) => Ok(*v),
            Some(e) => Err(self.wrong_type(e, "a point")),
        }
    }

    /// A `<vector>` (a `<point>` is accepted too, as Mitsuba does).
    pub fn get_vector(&self, name: &str, default: Vec3) -> SceneResult<Vec3> {
        match self.take(name) {
            None => Ok(default),
            Some(Entry { value: Value::Vector(v) | Value::Point(v), .. }) => Ok(*v),
            Some(e) => Err(self.wrong_type(e, "a vector")),
        }
    }

    /// A transform (`<transform>`), identity by default.
    pub fn get_transform(&self, name: &str) -> SceneResult<Mat4> {
        match self.take(name) {
            None => Ok(Mat4::IDENTITY),
            Some(Entry { value: Value::Transform(m), .. }) => Ok(*m),
            Some(e) => Err(self.wrong_type(e, "a transform")),
        }
    }

    /// A colour from `<rgb>`, `<spectrum>` or `<float>`, converted for its use.
    pub fn get_color(&self, name: &str, default: Rgb, usage: SpectrumUse) -> SceneResult<Rgb> {
        let Some(e) = self.take(name) else { return Ok(default) };
        let c = match &e.value {
            Value::Rgb(c) => *c,
            Value::Float(v) => Rgb::splat(*v as f32),
            Value::Integer(v) => Rgb::splat(*v as f32),
            Value::Spectrum(SpectrumValue::Constant(v)) => constant_spectrum_to_rgb(*v, usage),
            Value::Spectrum(SpectrumValue::List(w, v)) => spectrum_to_rgb(w, v, usage),
            _ => return Err(self.wrong_type(e, "a colour (rgb, spectrum or float)")),
        };
        if !c.is_finite() || c.r < 0.0 || c.g < 0.0 || c.b < 0.0 {
            return Err(SceneError::new(
                &e.loc,
                format!("property '{name}' must be finite and non-negative, not {c:?}"),
            ));
        }
        if usage == SpectrumUse::Reflectance && c.max_component() > 1.0 {
            return Err(SceneError::new(
                &e.loc,
                format!("reflectance '{name}' must lie in [0, 1], not ({}, {}, {})", c.r, c.g, c.b),
            ));
        }
        Ok(c)
    }

    /// The nested BSDFs in the order they were written, with their locations (marks them used).
    #[must_use]
    pub fn bsdfs(&self) -> Vec<(&Bsdf, &Location)> {
        let mut out = Vec::new();
        for o in &self.objects {
            if let Object::Bsdf(b) = &o.object {
                o.used.set(true);
                out.push((b, &o.loc));
            }
        }
        out
    }

    /// The one nested object with the XML tag `tag`, if any (marks it used); a second one is
    /// an error.
    pub fn single(&self, tag: &str) -> SceneResult<Option<&Object>> {
        let mut found = self.objects.iter().filter(|o| o.object.tag() == tag);
        let first = found.next();
        if let Some(second) = found.next() {
            return Err(SceneError::new(&second.loc, format!("a {} has one <{tag}>", self.class)));
        }
        Ok(first.map(|o| {
            o.used.set(true);
            &o.object
        }))
    }

    /// The nested textures whatever their names, in the order written (marks them used).
    #[must_use]
    pub fn textures(&self) -> Vec<(&Texture, &Location)> {
        let mut out = Vec::new();
        for o in &self.objects {
            if let Object::Texture(_, t) = &o.object {
                o.used.set(true);
                out.push((t, &o.loc));
            }
        }
        out
    }

    /// A colour that may be a texture: the nested or referenced texture named `name`, else
    /// [`Props::get_color`] as a constant texture.
    pub fn get_texture(&self, name: &str, default: Rgb, usage: SpectrumUse) -> SceneResult<Texture> {
        for o in &self.objects {
            if let Object::Texture(n, t) = &o.object
                && n == name
            {
                if self.has(name) {
                    return Err(SceneError::new(&o.loc, format!("'{name}' is given twice (a value and a texture)")));
                }
                o.used.set(true);
                return Ok(t.clone());
            }
        }
        Ok(Texture::Constant(self.get_color(name, default, usage)?))
    }

    /// A colour parameter that may be a texture ([`Param`]).
    pub fn get_param(&self, name: &str, default: Rgb, usage: SpectrumUse) -> SceneResult<Param> {
        Ok(Param::new(self.get_texture(name, default, usage)?))
    }

    /// A scalar parameter that may be a texture, read as its luminance; [`Param::value`] holds
    /// the number (or the texture's mean luminance) in every channel.
    pub fn get_float_param(&self, name: &str, default: f32) -> SceneResult<Param> {
        if let Some(e) = self.entries.iter().find(|e| e.name == name)
            && !matches!(e.value, Value::Float(_) | Value::Integer(_))
        {
            return Err(self.wrong_type(e, "a number or a texture"));
        }
        let mut p = Param::new(self.get_texture(name, Rgb::splat(default), SpectrumUse::Emission)?);
        if p.is_textured() {
            p.value = Rgb::splat(p.value.luminance());
        }
        Ok(p)
    }

    /// The properties by name and value, in the order they were set, without marking them
    /// used.
    pub fn entries(&self) -> impl Iterator<Item = (&str, &Value)> {
        self.entries.iter().map(|e| (e.name.as_str(), &e.value))
    }

    /// Ends the plugin's use of the bag: any property or nested object it did not query is an
    /// error.
    pub fn finish(&self) -> SceneResult<()> {
        if let Some(e) = self.entries.iter().find(|e| !e.used.get()) {
            return Err(SceneError::new(
                &e.loc,
                format!("unused parameter '{}' ({}) in {} '{}'", e.name, e.value.type_name(), self.class, self.plugin),
            ));
        }
        match self.objects.iter().find(|o| !o.used.get()) {
            None => Ok(()),
            Some(o) if matches!(&o.object, Object::Texture(n, _) if n.is_empty()) => Err(SceneError::new(
                &o.loc,
                format!("a texture inside {} '{}' needs the name of the parameter it gives", self.class, self.plugin),
            )),
            Some(o) => Err(SceneError::new(
                &o.loc,
                format!("{} '{}' cannot contain a <{}>", self.class, self.plugin, o.object.tag()),
            )),
        }
    }

    /// The error for a plugin type that foton does not have.
    #[must_use]
    pub fn unsupported(&self) -> SceneError {
        SceneError::new(&self.loc, format!("{} plugin '{}' is not supported", self.class, self.plugin))
    }
}
