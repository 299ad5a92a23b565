//! The vector instruction sets batch stepping is compiled for, and the one
//! this process uses.
//!
//! The batch kernels ([`crate::rows`], [`crate::closed`]) exist once per instruction set of
//! the target architecture, each with its own number of [`Lanes`]: on
//! x86-64 SSE2 (the baseline every x86-64 CPU has, 2 lanes), AVX2 (4) and
//! AVX-512F (8); NEON (2) on aarch64; portable code (4 lanes, baseline
//! instructions) elsewhere. An [`Isa`] exists only for an instruction set
//! the running CPU has (detected at run time), so a wheel built for generic
//! x86-64 uses the wide units where they exist and never executes an
//! instruction the CPU lacks. None of them uses fused multiply-add, so every
//! width gives the bits of stepping each robot alone.
//!
//! A process uses the widest set the CPU has, or the one named by the
//! environment variable [`ENV`], read once ([`chosen`]).
//!
//! [`Lanes`]: crate::lanes::Lanes

use std::sync::OnceLock;

/// The environment variable that forces an instruction set: one of the
/// names of [`Isa::detected`] (`avx512` is accepted for `avx512f`); unset or
/// empty for the widest the CPU has.
pub const ENV: &str = "BALLBOT_SIMD";

/// An instruction set the running CPU has, with the batch kernel compiled
/// for it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Isa(pub(crate) Kind);

/// The instruction sets of the target architecture, narrowest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    /// x86-64's baseline.
    #[cfg(target_arch = "x86_64")]
    Sse2,
    /// 256-bit vectors (without FMA).
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// 512-bit vectors (without FMA).
    #[cfg(target_arch = "x86_64")]
    Avx512f,
    /// aarch64's baseline.
    #[cfg(target_arch = "aarch64")]
    Neon,
    /// Any other architecture: its baseline instructions.
    #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
    Portable,
}

/// Every kind of the target architecture, narrowest first.
const KINDS: &[Kind] = &[
    #[cfg(target_arch = "x86_64")]
    Kind::Sse2,
    #[cfg(target_arch = "x86_64")]
    Kind::Avx2,
    #[cfg(target_arch = "x86_64")]
    Kind::Avx512f,
    #[cfg(target_arch = "aarch64")]
    Kind::Neon,
    #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
    Kind::Portable,
];

/// Every name [`Isa::named`] knows, on any architecture.
const KNOWN: [&str; 5] = ["sse2", "avx2", "avx512f", "neon", "portable"];

impl Kind {
    fn name(self) -> &'static str {
        match self {
            #[cfg(target_arch = "x86_64")]
            Kind::Sse2 => "sse2",
            #[cfg(target_arch = "x86_64")]
            Kind::Avx2 => "avx2",
            #[cfg(target_arch = "x86_64")]
            Kind::Avx512f => "avx512f",
            #[cfg(target_arch = "aarch64")]
            Kind::Neon => "neon",
            #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
            Kind::Portable => "portable",
        }
    }

    /// True if the running CPU has it.
    fn present(self) -> bool {
        match self {
            #[cfg(target_arch = "x86_64")]
            Kind::Sse2 => true,
            #[cfg(target_arch = "x86_64")]
            Kind::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Kind::Avx512f => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(target_arch = "aarch64")]
            Kind::Neon => true,
            #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
            Kind::Portable => true,
        }
    }
}

impl Isa {
    /// The instruction sets this CPU has, narrowest first (never empty: the
    /// architecture's baseline is always there).
    pub fn detected() -> Vec<Isa> {
        KINDS.iter().copied().filter(|k| k.present()).map(Isa).collect()
    }

    /// The widest instruction set this CPU has.
    pub fn widest() -> Isa {
        *Self::detected().last().expect("the baseline instruction set")
    }

    /// The instruction set called `name` (as [`Isa::name`] gives, or
    /// `avx512`), or why there is none.
    pub fn named(name: &str) -> Result<Isa, String> {
        let wanted = match name {
            "avx512" => "avx512f",
            other => other,
        };
        let have = || Self::detected().iter().map(|i| i.name()).collect::<Vec<_>>().join(", ");
        match Self::detected().into_iter().find(|i| i.name() == wanted) {
            Some(isa) => Ok(isa),
            None if KNOWN.contains(&wanted) => Err(format!("this CPU has no {wanted} (it has {})", have())),
            None => Err(format!("unknown instruction set {name:?}: expected one of {}", have())),
        }
    }

    /// Its lower-case name: `sse2`, `avx2`, `avx512f`, `neon` or `portable`.
    pub fn name(self) -> &'static str {
        self.0.name()
    }

    /// Robots per evaluation: `f64`s per vector (4 for portable code).
    pub fn lanes(self) -> usize {
        match self.0 {
            #[cfg(target_arch = "x86_64")]
            Kind::Sse2 => 2,
            #[cfg(target_arch = "x86_64")]
            Kind::Avx2 => 4,
            #[cfg(target_arch = "x86_64")]
            Kind::Avx512f => 8,
            #[cfg(target_arch = "aarch64")]
            Kind::Neon => 2,
            #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
            Kind::Portable => 4,
        }
    }

    /// The instruction set [`ENV`] names (the widest if it is unset or
    /// empty), or an error naming the variable and the problem.
    pub fn from_env() -> Result<Isa, String> {
        match std::env::var_os(ENV) {
            None => Ok(Self::widest()),
            Some(v) if v.is_empty() => Ok(Self::widest()),
            Some(v) => match v.to_str() {
                Some(name) => Self::named(name).map_err(|e| format!("{ENV}={name}: {e}")),
                None => Err(format!("{ENV} is not valid UTF-8: {v:?}")),
            },
        }
    }
}

/// The instruction set of this process: [`Isa::from_env`], read on the
/// first call.
pub fn chosen() -> Result<Isa, String> {
    static CHOSEN: OnceLock<Result<Isa, String>> = OnceLock::new();
    CHOSEN.get_or_init(Isa::from_env).clone()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detected_sets_are_named_and_widen() {
        let detected = Isa::detected();
        assert!(!detected.is_empty());
        for pair in detected.windows(2) {
            assert!(pair[0].lanes() <= pair[1].lanes(), "{pair:?}");
        }
        for isa in &detected {
            assert_eq!(Isa::named(isa.name()), Ok(*isa));
            assert!(KNOWN.contains(&isa.name()));
        }
        assert_eq!(Isa::widest(), *detected.last().unwrap());
    }

    #[test]
    fn a_missing_or_unknown_set_is_an_error() {
        let missing = KNOWN.iter().find(|n| Isa::detected().iter().all(|i| i.name() != **n));
        let missing = missing.expect("no CPU has every architecture's sets");
        let e = Isa::named(missing).unwrap_err();
        assert!(e.starts_with(&format!("this CPU has no {missing} (it has ")), "{e}");
        let e = Isa::named("avx3").unwrap_err();
        assert!(e.starts_with("unknown instruction set \"avx3\": expected one of "), "{e}");
        assert!(Isa::named("").is_err());
        assert!(Isa::named("AVX2").is_err());
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx512_is_avx512f() {
        assert_eq!(Isa::named("avx512"), Isa::named("avx512f"));
        assert_eq!(Isa::named("sse2").map(Isa::lanes), Ok(2));
    }
}
