//! The `.serialized` reader on arbitrary bytes, for the first two meshes of a file.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    for index in 0..2 {
        let _ = foton::shape::serialized::parse(data, index);
    }
});
