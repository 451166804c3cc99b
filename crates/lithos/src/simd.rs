//! The instruction sets the vectorised loops are compiled for, chosen at run time.
//!
//! A hot loop written so that the compiler vectorises it (independent iterations over
//! arrays, or lanes of a small fixed width) is compiled once per level by `at_level!`:
//! AVX-512, AVX2 and the target's baseline. The CPU picks the widest it has at start-up
//! (`Level::detected`), so that the default build runs on any x86-64 and still uses the
//! widest registers of the machine it runs on. The loops do the same operations in the
//! same order on every level (Rust never contracts a product into an add), so the level
//! never changes a bit.

/// The instruction set a vectorised loop runs with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    Avx512,
    Avx2,
    Base,
}

impl Level {
    /// The widest level this CPU has (detected once).
    pub fn detected() -> Level {
        static LEVEL: std::sync::OnceLock<Level> = std::sync::OnceLock::new();
        *LEVEL.get_or_init(|| {
            #[cfg(target_arch = "x86_64")]
            {
                if std::arch::is_x86_feature_detected!("avx512f") {
                    return Level::Avx512;
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    return Level::Avx2;
                }
            }
            Level::Base
        })
    }

    /// Every level this CPU can run (for the tests that compare them).
    pub fn available() -> Vec<Level> {
        match Level::detected() {
            Level::Avx512 => vec![Level::Avx512, Level::Avx2, Level::Base],
            Level::Avx2 => vec![Level::Avx2, Level::Base],
            Level::Base => vec![Level::Base],
        }
    }
}

/// Calls `$kernel::<generics>(args) [-> type]` compiled for `$level`: the macro writes a copy of the
/// call with the level's `#[target_feature]` for each level (the kernel, `#[inline(always)]`,
/// is compiled into each), and picks the one `$level` names. One list of levels for every
/// vectorised loop (the pairs' lanes, `dem::nonviscous`, `dem::orientation`, `fem::lanes`).
macro_rules! at_level {
    ($level:expr, $kernel:ident::<$($g:ident: $bound:path),*>($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)?) => {{
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx512f")]
        fn avx512<$($g: $bound),*>($($arg: $ty),*) $(-> $ret)? {
            $kernel::<$($g),*>($($arg),*)
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        fn avx2<$($g: $bound),*>($($arg: $ty),*) $(-> $ret)? {
            $kernel::<$($g),*>($($arg),*)
        }
        match $level {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Level::detected` found the CPU's features.
            $crate::simd::Level::Avx512 => unsafe { avx512::<$($g),*>($($arg),*) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            $crate::simd::Level::Avx2 => unsafe { avx2::<$($g),*>($($arg),*) },
            _ => $kernel::<$($g),*>($($arg),*),
        }
    }};
}
pub(crate) use at_level;

/// `W` f64 lanes as one value: each operation is one loop over the lanes that the compiler
/// keeps in vector registers (one instruction an operation where the level is as wide).
/// Written as a value, not as loops over arrays in memory: given loops over the lanes of
/// a block's arrays, the compiler vectorised across the wrong index and spilled every
/// partial sum to the stack.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(transparent)]
pub struct Lane<const W: usize>(pub [f64; W]);

impl<const W: usize> Lane<W> {
    #[inline(always)]
    pub fn splat(x: f64) -> Self {
        Lane([x; W])
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const W: usize> std::ops::$tr for Lane<W> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                let (a, b) = (self.0, o.0);
                Lane(std::array::from_fn(|l| a[l] $op b[l]))
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);

impl<const W: usize> std::ops::AddAssign for Lane<W> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
