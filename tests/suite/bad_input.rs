//! Bad input never panics: thousands of mutated scenes (absurd numbers, deleted text,
//! duplicated lines, truncation) either load or are refused with an error, and the ones that
//! load render without panicking.

use crate::common::test_scene;
use foton::integrator::{self, RenderOptions};
use foton::mitsuba::load_str;
use foton::sampler::Sampler;
use std::collections::HashMap;

const NASTY: [&str; 14] =
    ["nan", "inf", "-inf", "-1", "0", "1e38", "-1e38", "1e-45", "abc", "", "999999999999", "3.4e39", "0, 0, 0", "1 2"];

fn mutate(text: &str, s: &mut Sampler) -> String {
    let n = text.len();
    if n < 2 {
        return text.to_string();
    }
    let at = |s: &mut Sampler| ((s.next_1d() * n as f32) as usize).min(n - 1);
    // Mostly nasty values (they reach the plugins); sometimes broken XML.
    match (s.next_1d() * 10.0) as u32 {
        // Replace one attribute value by something nasty.
        0..=6 => {
            let quotes: Vec<usize> = text.match_indices("value=\"").map(|(i, _)| i + 7).collect();
            if quotes.is_empty() {
                return text.to_string();
            }
            let start = quotes[(s.next_1d() * quotes.len() as f32) as usize % quotes.len()];
            let Some(len) = text[start..].find('"') else { return text.to_string() };
            let end = start + len;
            let nasty = NASTY[(s.next_1d() * NASTY.len() as f32) as usize % NASTY.len()];
            format!("{}{nasty}{}", &text[..start], &text[end..])
        }
        // Delete a short range.
        7 => {
            let a = at(s);
            let b = (a + 1 + (s.next_1d() * 20.0) as usize).min(n);
            let (a, b) = (floor_char(text, a), floor_char(text, b));
            format!("{}{}", &text[..a], &text[b..])
        }
        // Duplicate a line.
        8 => {
            let lines: Vec<&str> = text.lines().collect();
            let i = (s.next_1d() * lines.len() as f32) as usize % lines.len();
            let mut out: Vec<&str> = lines.clone();
            out.insert(i, lines[i]);
            out.join("\n")
        }
        // Truncate.
        _ => text[..floor_char(text, at(s))].to_string(),
    }
}

fn floor_char(text: &str, mut i: usize) -> usize {
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

#[test]
fn mutated_scenes_never_panic() {
    let mut s = Sampler::new(2024, 0, 0);
    let (mut loaded, mut refused, mut rendered) = (0, 0, 0);
    for name in ["cornell-spheres", "mirror-caustic", "furnace", "caustic-point-floor"] {
        let original = std::fs::read_to_string(test_scene(name).join("scene.xml")).unwrap();
        for k in 0..250 {
            // One or two mutations on top of each other.
            let mut text = original.clone();
            for _ in 0..1 + (s.next_1d() * 2.0) as u32 {
                text = mutate(&text, &mut s);
            }
            let outcome = std::panic::catch_unwind(|| {
                let Ok(l) = load_str(&text, "scene.xml", &HashMap::new()) else { return (false, false) };
                let Ok(integrator) = integrator::create(&l.integrator) else { return (true, false) };
                // Render the small ones (the shipped scenes are 256²; a mutated film may be huge).
                if u64::from(l.scene.film.width) * u64::from(l.scene.film.height) > 300 * 300 {
                    return (true, false);
                }
                let img = integrator.render(&l.scene, &RenderOptions::new(1, 1)).image;
                assert_eq!(img.data.len() as u64, u64::from(l.scene.film.width) * u64::from(l.scene.film.height));
                (true, true)
            });
            match outcome {
                Ok((true, r)) => {
                    loaded += 1;
                    rendered += u32::from(r);
                }
                Ok((false, _)) => refused += 1,
                Err(_) => panic!("{name} mutation {k} panicked; the scene was:\n{text}"),
            }
        }
    }
    eprintln!("{loaded} mutated scenes loaded ({rendered} rendered), {refused} refused, none panicked");
    assert!(loaded > 40 && refused > 100, "the mutations should exercise both paths");
    // A loaded scene goes unrendered only when a mutation hits its integrator's values (max_depth,
    // rr_depth: integrator::create refuses it) or its film's (width, height: a film over 300²),
    // 4 of the 15 to 21 values of each scene: most loaded scenes render. A render path that is
    // skipped, or an integrator::create that always fails, renders none.
    assert!(2 * rendered > loaded, "only {rendered} of {loaded} loaded scenes rendered");
}
