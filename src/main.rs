//! The `foton` command line; everything happens in [`foton::cli`].

fn main() {
    keep_freed_memory();
    std::process::exit(foton::cli::main());
}

/// Keeps large freed blocks in glibc's heap instead of handing them back to the kernel: the
/// progressive integrators allocate and free tens of MB per pass (photons, their lookup
/// structure), and mapping them afresh cost a page fault per 4 KiB, about 6 % of an `sppm`
/// render's CPU time (`BENCHMARKS.md`). Memory stays at the largest pass's, flat over passes.
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets allocator parameters; no allocation is in flight yet.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 30);
        libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
    }
}
