//! Stage 2a: value elements (`<float>`, `<rgb>`, `<transform>`, ...) → typed [`Value`]s.

use super::xml::Element;
use crate::math::{Mat4, Rgb, Vec3, Vec4};
use crate::props::{SceneError, SceneResult, SpectrumValue, Value};

/// Tags that denote a value rather than an object.
pub const VALUE_TAGS: [&str; 9] =
    ["integer", "float", "boolean", "string", "rgb", "spectrum", "point", "vector", "transform"];

fn bad(e: &Element, what: &str, text: &str) -> SceneError {
    SceneError::new(&e.loc, format!("<{}>: cannot parse '{text}' as {what}", e.tag))
}

/// A float in Mitsuba's syntax.
pub fn parse_float(e: &Element, text: &str) -> SceneResult<f64> {
    let v: f64 = text.trim().parse().map_err(|_| bad(e, "a number", text))?;
    if v.is_finite() { Ok(v) } else { Err(bad(e, "a finite number", text)) }
}

/// A list of floats separated by commas and/or whitespace.
pub fn parse_floats(e: &Element, text: &str) -> SceneResult<Vec<f64>> {
    text.split(|c: char| c == ',' || c.is_whitespace()).filter(|s| !s.is_empty()).map(|s| parse_float(e, s)).collect()
}

fn parse_vec3(e: &Element, text: &str) -> SceneResult<Vec3> {
    let v = parse_floats(e, text)?;
    match v.as_slice() {
        [x] => Ok(Vec3::splat(*x as f32)),
        [x, y, z] => Ok(Vec3::new(*x as f32, *y as f32, *z as f32)),
        _ => Err(bad(e, "one or three numbers", text)),
    }
}

/// `x`/`y`/`z` attributes (missing ones are `default`) or a `value` of three numbers.
fn xyz(e: &Element, default: f32) -> SceneResult<Vec3> {
    if let Some(v) = e.attr("value") {
        if ["x", "y", "z"].iter().any(|a| e.attr(a).is_some()) {
            return Err(SceneError::new(&e.loc, format!("<{}>: give either 'value' or x/y/z, not both", e.tag)));
        }
        return parse_vec3(e, v);
    }
    let get = |a: &str| e.attr(a).map_or(Ok(default), |t| parse_float(e, t).map(|v| v as f32));
    Ok(Vec3::new(get("x")?, get("y")?, get("z")?))
}

/// Parses a value element into (name, value).
pub fn parse_value(e: &Element) -> SceneResult<(String, Value)> {
    if e.tag == "transform" {
        e.check_attrs(&["name"])?;
        return Ok((e.required("name")?.to_string(), Value::Transform(parse_transform(e)?)));
    }
    if !e.children.is_empty() {
        return Err(SceneError::new(&e.children[0].loc, format!("<{}> cannot contain <{}>", e.tag, e.children[0].tag)));
    }
    let name = e.required("name")?.to_string();
    let value = match e.tag.as_str() {
        "point" | "vector" => {
            e.check_attrs(&["name", "value", "x", "y", "z"])?;
            let v = xyz(e, 0.0)?;
            if e.tag == "point" { Value::Point(v) } else { Value::Vector(v) }
        }
        "spectrum" => {
            e.check_attrs(&["name", "value"])?;
            Value::Spectrum(parse_spectrum(e, e.required("value")?)?)
        }
        tag => {
            e.check_attrs(&["name", "value"])?;
            let text = e.required("value")?;
            match tag {
                "integer" => Value::Integer(text.trim().parse().map_err(|_| bad(e, "an integer", text))?),
                "float" => Value::Float(parse_float(e, text)?),
                "boolean" => match text.trim().to_ascii_lowercase().as_str() {
                    "true" => Value::Boolean(true),
                    "false" => Value::Boolean(false),
                    _ => return Err(bad(e, "a boolean (true or false)", text)),
                },
                "string" => Value::String(text.to_string()),
                "rgb" => {
                    let v = parse_vec3(e, text)?;
                    Value::Rgb(Rgb::new(v.x, v.y, v.z))
                }
                _ => unreachable!("parse_value is only called for VALUE_TAGS"),
            }
        }
    };
    Ok((name, value))
}

/// `value="0.5"` or `value="400:0.1, 500:0.3"`.
fn parse_spectrum(e: &Element, text: &str) -> SceneResult<SpectrumValue> {
    if !text.contains(':') {
        return Ok(SpectrumValue::Constant(parse_float(e, text)? as f32));
    }
    let (mut w, mut v) = (Vec::new(), Vec::new());
    for pair in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (l, x) = pair.split_once(':').ok_or_else(|| bad(e, "a wavelength:value pair", pair))?;
        let (l, x) = (parse_float(e, l)? as f32, parse_float(e, x)? as f32);
        if w.last().is_some_and(|&last| l <= last) {
            return Err(SceneError::new(&e.loc, "<spectrum>: wavelengths must increase"));
        }
        w.push(l);
        v.push(x);
    }
    if w.is_empty() {
        return Err(bad(e, "a spectrum", text));
    }
    Ok(SpectrumValue::List(w, v))
}

/// A `<transform>`: its steps compose in the order written (each one applied after the last).
pub fn parse_transform(e: &Element) -> SceneResult<Mat4> {
    let mut m = Mat4::IDENTITY;
    for step in &e.children {
        let s = match step.tag.as_str() {
            "translate" => {
                step.check_attrs(&["x", "y", "z", "value"])?;
                Mat4::from_translation(xyz(step, 0.0)?)
            }
            "scale" => {
                step.check_attrs(&["x", "y", "z", "value"])?;
                Mat4::from_scale(xyz(step, 1.0)?)
            }
            "rotate" => {
                step.check_attrs(&["x", "y", "z", "value", "angle"])?;
                let axis = xyz(step, 0.0)?;
                let angle = parse_float(step, step.required("angle")?)? as f32;
                let axis = axis
                    .try_normalize()
                    .ok_or_else(|| SceneError::new(&step.loc, "<rotate>: the axis must not be zero"))?;
                // Right-handed rotation by `angle` degrees (Rodrigues).
                Mat4::from_axis_angle(axis, angle.to_radians())
            }
            "matrix" => {
                step.check_attrs(&["value"])?;
                let v = parse_floats(step, step.required("value")?)?;
                let f: Vec<f32> = v.iter().map(|&x| x as f32).collect();
                // Mitsuba writes matrices row by row.
                match f.len() {
                    16 => Mat4::from_cols_array(&[
                        f[0], f[4], f[8], f[12], f[1], f[5], f[9], f[13], f[2], f[6], f[10], f[14], f[3], f[7], f[11],
                        f[15],
                    ]),
                    9 => Mat4::from_cols(
                        Vec4::new(f[0], f[3], f[6], 0.0),
                        Vec4::new(f[1], f[4], f[7], 0.0),
                        Vec4::new(f[2], f[5], f[8], 0.0),
                        Vec4::W,
                    ),
                    n => return Err(SceneError::new(&step.loc, format!("<matrix> needs 9 or 16 numbers, not {n}"))),
                }
            }
            "lookat" => {
                step.check_attrs(&["origin", "target", "up"])?;
                let origin = parse_vec3(step, step.required("origin")?)?;
                let target = parse_vec3(step, step.required("target")?)?;
                let up = step.attr("up").map_or(Ok(Vec3::Y), |u| parse_vec3(step, u))?;
                look_at(origin, target, up).ok_or_else(|| {
                    SceneError::new(
                        &step.loc,
                        "<lookat>: origin equals target, or 'up' is parallel to the view direction",
                    )
                })?
            }
            other => return Err(SceneError::new(&step.loc, format!("unknown transform step <{other}>"))),
        };
        if !s.is_finite() || s.determinant() == 0.0 {
            return Err(SceneError::new(&step.loc, format!("<{}> gives a singular transform", step.tag)));
        }
        m = s * m;
    }
    Ok(m)
}

/// Mitsuba's look-at frame: columns (left, up, dir, origin), with left = up × dir.
fn look_at(origin: Vec3, target: Vec3, up: Vec3) -> Option<Mat4> {
    let dir = (target - origin).try_normalize()?;
    let left = up.cross(dir).try_normalize()?;
    let new_up = dir.cross(left);
    Some(Mat4::from_cols(left.extend(0.0), new_up.extend(0.0), dir.extend(0.0), origin.extend(1.0)))
}
