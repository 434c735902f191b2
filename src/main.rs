//! The `foton` command line; everything happens in [`foton::cli`].

fn main() {
    std::process::exit(foton::cli::main());
}
