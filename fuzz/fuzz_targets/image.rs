//! The image readers (textures, environment maps, references) on arbitrary bytes. The first
//! byte picks the decoder as a file's extension would: EXR, PFM, or PNG/JPEG/HDR by content.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&pick, bytes)) = data.split_first() else { return };
    let ext = ["exr", "pfm", "png"][usize::from(pick % 3)];
    let _ = foton::texture::decode_image(bytes, ext, pick & 4 != 0);
});
