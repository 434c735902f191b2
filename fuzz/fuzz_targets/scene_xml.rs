//! The scene loader on arbitrary text: every input is a scene or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::collections::HashMap;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = foton::mitsuba::load_str(text, "fuzz.xml", &HashMap::new());
    }
});
