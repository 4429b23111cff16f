//! Casting MuJoCo's flat C arrays to sized Rust slices.

/// View `n` rows of `T` at `p` (e.g. `T = [f64; 3]` over an `nbody x 3` array).
///
/// # Safety
/// `p` must point to at least `n * size_of::<T>()` valid bytes of `T`-compatible data that
/// outlive `'a` and are not mutated meanwhile. `p` may be null only when `n == 0`.
pub(crate) unsafe fn rows<'a, T, P>(p: *mut P, n: usize) -> &'a [T] {
    if n == 0 {
        return &[];
    }
    debug_assert!(!p.is_null());
    std::slice::from_raw_parts(p.cast::<T>(), n)
}

/// Mutable variant of [`rows`].
///
/// # Safety
/// As for [`rows`], and no other reference to the data may exist during `'a`.
pub(crate) unsafe fn rows_mut<'a, T, P>(p: *mut P, n: usize) -> &'a mut [T] {
    if n == 0 {
        return &mut [];
    }
    debug_assert!(!p.is_null());
    std::slice::from_raw_parts_mut(p.cast::<T>(), n)
}
