//! Stage 1 of the loader: XML text → a tree of elements that remember file:line:col, with
//! `<include>` spliced in, `<default>` and `-D` values substituted for `$name`, and scenes of
//! Mitsuba 0.x upgraded to 3.x parameter names.

use crate::props::{Location, SceneError, SceneResult};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One XML element after stage 1.
#[derive(Clone, Debug)]
pub struct Element {
    /// Tag name.
    pub tag: String,
    /// Attributes in document order, `$name` already substituted.
    pub attrs: Vec<(String, String)>,
    /// Child elements.
    pub children: Vec<Element>,
    /// Where the element starts.
    pub loc: Location,
    /// Directory of the file it came from (relative paths resolve against it).
    pub dir: Arc<PathBuf>,
    /// The major version of the file it came from (0 for Mitsuba 0.x files): plugins whose
    /// defaults changed between versions read it.
    pub major: u32,
}

impl Element {
    /// An attribute's value.
    #[must_use]
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attrs.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_str())
    }

    /// An attribute that must be present.
    pub fn required(&self, name: &str) -> SceneResult<&str> {
        self.attr(name)
            .ok_or_else(|| SceneError::new(&self.loc, format!("<{}> needs the attribute '{name}'", self.tag)))
    }

    /// Fails on any attribute outside `allowed`.
    pub fn check_attrs(&self, allowed: &[&str]) -> SceneResult<()> {
        match self.attrs.iter().find(|(n, _)| !allowed.contains(&n.as_str())) {
            Some((n, _)) => Err(SceneError::new(&self.loc, format!("unexpected attribute '{n}' in <{}>", self.tag))),
            None => Ok(()),
        }
    }
}

/// Parses `path` and everything it includes. `defines` (from `-D`) win over `<default>`.
pub fn parse_scene(path: &Path, defines: &HashMap<String, String>) -> SceneResult<Element> {
    let mut vars = defines.clone();
    let mut root = parse_file(path, None)?;
    if root.tag != "scene" {
        return Err(SceneError::new(&root.loc, format!("the root element must be <scene>, not <{}>", root.tag)));
    }
    let version = root.required("version")?.to_string();
    let major =
        parse_version(&version).ok_or_else(|| SceneError::new(&root.loc, format!("bad scene version '{version}'")))?;
    if major > 3 {
        return Err(SceneError::new(&root.loc, format!("scene version {version} is newer than 3.x")));
    }
    let children = std::mem::take(&mut root.children);
    let mut budget = MAX_ELEMENTS;
    root.children = expand(children, &mut vars, major, 0, &mut budget)?;
    root.check_attrs(&["version"])?;
    Ok(root)
}

fn parse_version(v: &str) -> Option<u32> {
    let mut it = v.split('.');
    let major = it.next()?.parse().ok()?;
    if it.all(|p| p.parse::<u32>().is_ok()) { Some(major) } else { None }
}

fn read_error(path: &Path, from: Option<&Location>, e: &str) -> SceneError {
    let loc = from.cloned().unwrap_or(Location { file: Arc::new(path.to_path_buf()), line: 1, col: 1 });
    SceneError::new(&loc, e)
}

fn parse_file(path: &Path, from: Option<&Location>) -> SceneResult<Element> {
    let bytes = crate::file::read(path).map_err(|e| read_error(path, from, &e))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        read_error(
            path,
            from,
            &format!("'{}' is not UTF-8 text (byte {})", path.display(), e.utf8_error().valid_up_to() + 1),
        )
    })?;
    let file = Arc::new(path.to_path_buf());
    let dir = Arc::new(path.parent().map(Path::to_path_buf).unwrap_or_default());
    let doc = roxmltree::Document::parse(&text).map_err(|e| {
        let p = e.pos();
        // roxmltree ends its message with the position, which the location already gives.
        let text = e.to_string();
        let text = text.strip_suffix(&format!(" at {}:{}", p.row, p.col)).unwrap_or(&text).to_string();
        SceneError {
            loc: Location { file: file.clone(), line: p.row, col: p.col },
            message: format!("malformed XML: {text}"),
        }
    })?;
    // Depth first with an explicit stack: the element tree is built by recursion, which a file
    // nested thousands of levels deep would otherwise overflow.
    let mut stack = vec![(doc.root_element(), 1usize)];
    while let Some((node, depth)) = stack.pop() {
        if depth > MAX_DEPTH {
            let p = doc.text_pos_at(node.range().start);
            return Err(SceneError {
                loc: Location { file: file.clone(), line: p.row, col: p.col },
                message: format!("elements are nested more than {MAX_DEPTH} deep"),
            });
        }
        stack.extend(node.children().filter(|c| c.is_element()).map(|c| (c, depth + 1)));
    }
    Ok(convert(&doc, doc.root_element(), &file, &dir))
}

/// The deepest nesting of elements a scene file may have (Mitsuba's own scenes need under 10).
const MAX_DEPTH: usize = 256;

/// The most elements a scene may have once its includes are spliced in: files that include
/// each other many times over would otherwise multiply without end.
const MAX_ELEMENTS: usize = 1 << 21;

/// The longest attribute value after `$name` substitution: defaults built from defaults
/// double at each step.
const MAX_ATTRIBUTE: usize = 1 << 20;

fn convert(doc: &roxmltree::Document, node: roxmltree::Node, file: &Arc<PathBuf>, dir: &Arc<PathBuf>) -> Element {
    let pos = doc.text_pos_at(node.range().start);
    Element {
        tag: node.tag_name().name().to_string(),
        attrs: node.attributes().map(|a| (a.name().to_string(), a.value().to_string())).collect(),
        children: node.children().filter(|c| c.is_element()).map(|c| convert(doc, c, file, dir)).collect(),
        loc: Location { file: file.clone(), line: pos.row, col: pos.col },
        dir: dir.clone(),
        major: 3,
    }
}

/// Processes `<default>` and `<include>` in document order and substitutes `$name`.
fn expand(
    children: Vec<Element>,
    vars: &mut HashMap<String, String>,
    major: u32,
    depth: u32,
    budget: &mut usize,
) -> SceneResult<Vec<Element>> {
    let mut out = Vec::new();
    for mut e in children {
        if *budget == 0 {
            return Err(SceneError::new(&e.loc, format!("the scene has more than {MAX_ELEMENTS} elements")));
        }
        *budget -= 1;
        substitute(&mut e, vars)?;
        match e.tag.as_str() {
            "default" => {
                e.check_attrs(&["name", "value"])?;
                let name = e.required("name")?.to_string();
                let value = e.required("value")?.to_string();
                vars.entry(name).or_insert(value);
            }
            "include" => {
                e.check_attrs(&["filename"])?;
                if depth > 16 {
                    return Err(SceneError::new(&e.loc, "includes nested more than 16 deep (a cycle?)"));
                }
                let path = e.dir.join(e.required("filename")?);
                let inc = parse_file(&path, Some(&e.loc))?;
                if inc.tag != "scene" {
                    return Err(SceneError::new(
                        &inc.loc,
                        format!("an included file must hold a <scene>, not <{}>", inc.tag),
                    ));
                }
                let v = inc.attr("version").and_then(parse_version).unwrap_or(major);
                out.extend(expand(inc.children, vars, v, depth + 1, budget)?);
            }
            _ => {
                e.major = major;
                if major < 2 {
                    upgrade_v0(&mut e);
                }
                let kids = std::mem::take(&mut e.children);
                e.children = expand(kids, vars, major, depth, budget)?;
                out.push(e);
            }
        }
    }
    Ok(out)
}

/// Replaces `$name` in every attribute by its value.
fn substitute(e: &mut Element, vars: &HashMap<String, String>) -> SceneResult<()> {
    for (_, value) in &mut e.attrs {
        if !value.contains('$') {
            continue;
        }
        let mut out = String::new();
        let mut rest = value.as_str();
        while let Some(i) = rest.find('$') {
            out.push_str(&rest[..i]);
            let tail = &rest[i + 1..];
            let len = tail.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(tail.len());
            let name = &tail[..len];
            match vars.get(name) {
                Some(v) if !name.is_empty() => {
                    if out.len() + v.len() > MAX_ATTRIBUTE {
                        return Err(SceneError::new(
                            &e.loc,
                            format!("'${name}' makes the attribute longer than {MAX_ATTRIBUTE} bytes"),
                        ));
                    }
                    out.push_str(v);
                }
                _ => {
                    return Err(SceneError::new(
                        &e.loc,
                        format!("'${name}' is not defined (give it with -D {name}=... or a <default>)"),
                    ));
                }
            }
            rest = &tail[len..];
        }
        out.push_str(rest);
        *value = out;
    }
    Ok(())
}

/// Mitsuba 0.x wrote parameter names in camelCase (`toWorld`, `sampleCount`); 3.x uses
/// snake_case. Upgrades the `name` attribute as Mitsuba 3's own loader does.
fn upgrade_v0(e: &mut Element) {
    for (n, v) in &mut e.attrs {
        if n == "name" {
            // An underscore before an upper-case letter that follows a lower-case one or a
            // digit: `intIOR` → `int_ior`, `toWorld` → `to_world`.
            let mut s = String::new();
            let mut prev = ' ';
            for c in v.chars() {
                if c.is_ascii_uppercase() && (prev.is_ascii_lowercase() || prev.is_ascii_digit()) {
                    s.push('_');
                }
                s.push(c.to_ascii_lowercase());
                prev = c;
            }
            *v = s;
        }
    }
}
