//! Fixed-length arrays that the kernel is asked to back with 2 MiB pages where they are large
//! (Linux's transparent huge pages, `madvise(MADV_HUGEPAGE)`, as Embree allocates its trees).
//! A ray through a big tree reads nodes and triangles from all over it; with 4 KiB pages most
//! of those reads also miss the TLB, whose entries then cover 512 times as much memory
//! (`BENCHMARKS.md`, "A 10 M-triangle mesh").

use std::fmt;
use std::ops::{Deref, DerefMut};
use std::ptr::NonNull;

/// Arrays of at least this many bytes get a mapping of their own, in huge pages.
const HUGE: usize = 2 << 20;

/// A boxed slice that lives in huge pages when it is at least [`HUGE`] bytes long and the
/// kernel grants them (elsewhere, or when it does not, in ordinary memory: the pages are a
/// hint, never a condition).
pub(super) struct HugeArray<T: Copy> {
    ptr: NonNull<T>,
    len: usize,
    /// The mapping that holds the items, and its length; null where they are a `Box<[T]>`.
    map: *mut libc::c_void,
    map_len: usize,
}

// SAFETY: a `HugeArray` owns its items alone, as a `Box<[T]>` does.
unsafe impl<T: Copy + Send> Send for HugeArray<T> {}
// SAFETY: shared references only read.
unsafe impl<T: Copy + Sync> Sync for HugeArray<T> {}

impl<T: Copy> HugeArray<T> {
    /// The items of `items`, moved into huge pages if they are large.
    pub(super) fn new(items: Vec<T>) -> HugeArray<T> {
        if size_of_val(items.as_slice()) >= HUGE
            && let Some(array) = HugeArray::<T>::mapped(items.len())
        {
            // SAFETY: the mapping holds room for `items.len()` values of T, aligned, apart
            // from `items`.
            unsafe { std::ptr::copy_nonoverlapping(items.as_ptr(), array.ptr.as_ptr(), items.len()) };
            return array;
        }
        HugeArray::boxed(items)
    }

    /// `len` copies of `value`, in huge pages if they are large (written there, so that a big
    /// array is never held twice).
    pub(super) fn filled(value: T, len: usize) -> HugeArray<T> {
        if size_of::<T>().saturating_mul(len) >= HUGE
            && let Some(array) = HugeArray::<T>::mapped(len)
        {
            for i in 0..len {
                // SAFETY: the mapping holds room for `len` values of T, aligned.
                unsafe { array.ptr.as_ptr().add(i).write(value) };
            }
            return array;
        }
        HugeArray::boxed(vec![value; len])
    }

    fn boxed(items: Vec<T>) -> HugeArray<T> {
        let len = items.len();
        let ptr = NonNull::from(Box::leak(items.into_boxed_slice())).cast::<T>();
        HugeArray { ptr, len, map: std::ptr::null_mut(), map_len: 0 }
    }

    /// Room for `len` items in a mapping of their own, its pages advised huge before they are
    /// first touched (so the kernel can back them with huge pages from the first fault). The
    /// caller writes all `len` items before the array is read.
    #[cfg(target_os = "linux")]
    fn mapped(len: usize) -> Option<HugeArray<T>> {
        let bytes = size_of::<T>().checked_mul(len)?.next_multiple_of(HUGE);
        // One huge page more than needed, so that an aligned run of `bytes` fits.
        let map_len = bytes + HUGE;
        // SAFETY: a new private anonymous mapping; nothing else refers to its memory.
        let map = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                map_len,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
                -1,
                0,
            )
        };
        if map == libc::MAP_FAILED {
            return None;
        }
        let start = map.cast::<u8>().wrapping_add(map.cast::<u8>().align_offset(HUGE));
        // SAFETY: `start..start + bytes` lies within the mapping; the advice only asks (an
        // error leaves ordinary pages, which is no error for us).
        unsafe { libc::madvise(start.cast(), bytes, libc::MADV_HUGEPAGE) };
        // `start` is aligned to 2 MiB, more than any T here needs.
        Some(HugeArray { ptr: NonNull::new(start.cast::<T>())?, len, map, map_len })
    }

    #[cfg(not(target_os = "linux"))]
    fn mapped(_: usize) -> Option<HugeArray<T>> {
        None
    }
}

impl<T: Copy> Deref for HugeArray<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        // SAFETY: `ptr` holds `len` initialised items for as long as `self` lives.
        unsafe { std::slice::from_raw_parts(self.ptr.as_ptr(), self.len) }
    }
}

impl<T: Copy> DerefMut for HugeArray<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        // SAFETY: as in `deref`, and `&mut self` makes this the only reference.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.as_ptr(), self.len) }
    }
}

impl<T: Copy> Drop for HugeArray<T> {
    fn drop(&mut self) {
        if self.map.is_null() {
            // SAFETY: `ptr` and `len` are those of the leaked box, which nothing else holds.
            drop(unsafe { Box::from_raw(std::ptr::slice_from_raw_parts_mut(self.ptr.as_ptr(), self.len)) });
        } else {
            // SAFETY: the mapping `mapped` made (only on Linux); its items are Copy, so need
            // no drop.
            #[cfg(target_os = "linux")]
            unsafe {
                libc::munmap(self.map, self.map_len)
            };
        }
    }
}

impl<T: Copy> Clone for HugeArray<T> {
    fn clone(&self) -> HugeArray<T> {
        HugeArray::new(self.to_vec())
    }
}

impl<T: Copy> Default for HugeArray<T> {
    fn default() -> HugeArray<T> {
        HugeArray::new(Vec::new())
    }
}

impl<T: Copy + fmt::Debug> fmt::Debug for HugeArray<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_and_large_arrays_hold_their_items() {
        for len in [0usize, 1, 1000, HUGE / 4 + 7, 3 * HUGE / 4] {
            let items: Vec<u32> = (0..len as u32).map(|i| i.wrapping_mul(2_654_435_761)).collect();
            let mut a = HugeArray::new(items.clone());
            assert_eq!(&*a, items.as_slice(), "{len} items");
            assert!(HugeArray::filled(7u32, len).iter().all(|&x| x == 7) && HugeArray::filled(7u32, len).len() == len);
            assert_eq!(a.as_ptr().align_offset(align_of::<u32>()), 0);
            if let Some(x) = a.last_mut() {
                *x = 5;
            }
            let b = a.clone();
            assert_eq!(&*b, &*a);
            if size_of_val(items.as_slice()) >= HUGE {
                assert_eq!(a.as_ptr().align_offset(HUGE), 0, "a large array starts on a huge page");
            }
        }
    }
}
