//! What the batch kernels share: a model in both arithmetics, and the
//! wrappers that compile a lanes model's derivative for an instruction set.

use ballbot_core::{Dynamics, Real};

use crate::lanes::Lanes;

/// A model in both arithmetics: `f64`, and `L` lanes where it has that form.
pub(crate) struct Models<'a, S, D> {
    /// The model alone.
    pub scalar: &'a S,
    /// The model in lanes (`None`: every robot alone).
    pub lanes: Option<D>,
}

/// One control period of `L` closed loops in lanes: [`rk4_period`] from
/// the sample at `t` (s) with RK4 steps of `h` (s), not asked to stop
/// (so never `None`).
///
/// [`rk4_period`]: ballbot_core::sim::rk4_period
#[inline(always)]
pub(crate) fn lanes_period<D, const N: usize, const M: usize, const L: usize>(
    model: &D,
    t: f64,
    x: &[Lanes<L>; N],
    u: &[Lanes<L>; M],
    h: f64,
    substeps: usize,
) -> Option<[Lanes<L>; N]>
where
    D: Dynamics<Lanes<L>, N, M>,
{
    ballbot_core::sim::rk4_period(model, Lanes::lit(t), x, u, Lanes::lit(h), substeps, || false)
}

/// The kernel and the model's derivative compiled for the x86-64
/// instruction sets beyond the baseline.
///
/// A function compiled for an instruction set (`#[target_feature]`) may
/// only run where the CPU has it: the lanes models are made, and the kernels
/// called, only for an [`crate::Isa`], which exists only for a set the CPU has.
/// The derivative gets a function of its own compiled for the set, which
/// calls the model once: a model the compiler inlines there runs in the
/// set's instructions, one it leaves out of line in the baseline's (still
/// `L` lanes wide). The core's feature `always-inline` makes the ballbot's
/// derivative inline for this; its general (irregular wheel set) dynamics stay out of
/// line and run in the baseline's instructions.
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
pub(crate) mod x86 {
    use super::{lanes_period, Models};
    use crate::lanes::Lanes;
    use crate::rows::{rk4_rows, Chunk};
    use ballbot_core::Dynamics;

    macro_rules! compiled_for {
        ($isa:ident, $rows:ident, $period:ident, $feature:literal) => {
            #[doc = concat!("A lanes model whose derivative runs in ", $feature, " instructions.")]
            pub struct $isa<D>(D);

            impl<D> $isa<D> {
                #[doc = concat!("`model` for ", $feature, ".")]
                ///
                /// # Safety
                ///
                /// The CPU must have the instruction set.
                pub unsafe fn new(model: D) -> Self {
                    Self(model)
                }
            }

            impl<D, const L: usize, const N: usize, const M: usize> Dynamics<Lanes<L>, N, M> for $isa<D>
            where
                D: Dynamics<Lanes<L>, N, M>,
            {
                #[inline(always)]
                fn derivative(&self, t: Lanes<L>, x: &[Lanes<L>; N], u: &[Lanes<L>; M]) -> [Lanes<L>; N] {
                    // Out of line, so that the model has one call, here,
                    // where the compiler may inline it into these
                    // instructions; inlined into the kernel, it would leave
                    // the model four calls.
                    #[inline(never)]
                    #[target_feature(enable = $feature)]
                    unsafe fn derivative<D, const L: usize, const N: usize, const M: usize>(
                        model: &D,
                        t: Lanes<L>,
                        x: &[Lanes<L>; N],
                        u: &[Lanes<L>; M],
                    ) -> [Lanes<L>; N]
                    where
                        D: Dynamics<Lanes<L>, N, M>,
                    {
                        model.derivative(t, x, u)
                    }
                    // SAFETY: `new`'s caller made sure the CPU has it.
                    unsafe { derivative(&self.0, t, x, u) }
                }
            }

            #[doc = concat!("[`rk4_rows`] in ", $feature, " instructions.")]
            ///
            /// # Safety
            ///
            /// The CPU must have the instruction set.
            #[target_feature(enable = $feature)]
            pub unsafe fn $rows<S, D, const N: usize, const M: usize, const L: usize>(
                model: &Models<'_, S, $isa<D>>,
                chunk: Chunk<'_>,
                stopped: &mut dyn FnMut(usize) -> bool,
            ) -> Option<Vec<usize>>
            where
                S: Dynamics<f64, N, M>,
                D: Dynamics<Lanes<L>, N, M>,
            {
                rk4_rows(model, chunk, stopped)
            }

            #[doc = concat!("[`lanes_period`] in ", $feature, " instructions.")]
            ///
            /// # Safety
            ///
            /// The CPU must have the instruction set.
            #[target_feature(enable = $feature)]
            pub unsafe fn $period<D, const N: usize, const M: usize, const L: usize>(
                model: &$isa<D>,
                t: f64,
                x: &[Lanes<L>; N],
                u: &[Lanes<L>; M],
                h: f64,
                substeps: usize,
            ) -> Option<[Lanes<L>; N]>
            where
                D: Dynamics<Lanes<L>, N, M>,
            {
                lanes_period(model, t, x, u, h, substeps)
            }
        };
    }

    compiled_for!(Avx2, avx2_rows, avx2_period, "avx2");
    compiled_for!(Avx512f, avx512f_rows, avx512f_period, "avx512f");
}
