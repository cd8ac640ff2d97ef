//! Ties each opaque caller-owned storage struct to the core type it holds.

/// An opaque storage struct of the C ABI and the core type it holds after its tag.
pub(super) trait Opaque: Sized {
    type Inner: Copy;
    const MAGIC: u64;
}

/// Declares that `$outer` stores a `$inner` behind the tag `$magic`, and proves at compile time
/// that the storage is large and aligned enough.
macro_rules! opaque {
    ($outer:ty, $inner:ty, $magic:expr) => {
        impl $crate::ffi::opaque::Opaque for $outer {
            type Inner = $inner;
            const MAGIC: u64 = $magic;
        }
        const _: () = assert!(
            core::mem::size_of::<$inner>() <= core::mem::size_of::<$outer>() - 8
                && core::mem::align_of::<$inner>() <= 8
                && core::mem::align_of::<$outer>() == 8,
            "opaque storage too small for the core type: enlarge it (this changes the C ABI)"
        );
    };
}
