//! Energy dissipation: none, viscous contact damping calibrated to a coefficient of
//! restitution, or PFC-style local (non-viscous) damping of each particle's unbalanced force.

use crate::math::Vector;
use serde::{Deserialize, Serialize};

/// How energy is dissipated. Serialised as `{ "model": "none" }`,
/// `{ "model": "viscous", "restitution": e }` or `{ "model": "local", "alpha": α }`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum Damping {
    /// No dissipation: impacts are perfectly elastic and energy is conserved.
    #[default]
    None,
    /// Viscous dashpots in the normal and tangential directions of every contact, of the
    /// Tsuji/LIGGGHTS form F_d = 2√(5/6) β √(S m*) v with S the tangent stiffness. β is
    /// calibrated so that a binary Hertz impact rebounds with exactly `restitution`.
    Viscous {
        /// Target normal coefficient of restitution e, in (0, 1].
        restitution: f64,
    },
    /// PFC local damping: each component of a particle's unbalanced force and moment is
    /// reduced by α |F| in the direction opposing its velocity (Itasca 2005). Suited to
    /// quasi-static loading.
    Local {
        /// Damping coefficient α, in [0, 1).
        alpha: f64,
    },
}

/// PFC local damping of one particle's unbalanced force or moment `f` (Itasca 2005):
/// each component loses α |f_k| against the velocity component v_k, and nothing where
/// v_k = 0, so that a particle at rest is neither pushed on nor held back.
#[inline]
pub(crate) fn local_damping(f: Vector, v: &Vector, alpha: f64) -> Vector {
    Vector::from_fn(|k, _| f[k] - alpha * f[k].abs() * sign(v[k]))
}

/// The sign of `x`, 0 at 0 (unlike `f64::signum`, which gives 1 at +0).
#[inline]
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

impl Damping {
    /// Checks the parameters, naming the offending field.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        match *self {
            Damping::None => Ok(()),
            Damping::Viscous { restitution } => {
                if restitution.is_finite() && restitution > 0.0 && restitution <= 1.0 {
                    Ok(())
                } else {
                    Err((
                        "restitution",
                        format!("must lie in (0, 1], got {restitution}"),
                    ))
                }
            }
            Damping::Local { alpha } => {
                if alpha.is_finite() && (0.0..1.0).contains(&alpha) {
                    Ok(())
                } else {
                    Err(("alpha", format!("must lie in [0, 1), got {alpha}")))
                }
            }
        }
    }

    /// The dimensionless dashpot ratio β of the viscous model (0 for the others).
    pub fn viscous_ratio(&self) -> f64 {
        match *self {
            Damping::Viscous { restitution } => calibrated_beta(restitution),
            _ => 0.0,
        }
    }

    /// The local damping coefficient α (0 unless the model is `local`).
    pub fn local_alpha(&self) -> f64 {
        match *self {
            Damping::Local { alpha } => alpha,
            _ => 0.0,
        }
    }
}

/// The closed-form estimate β = −ln e / √(ln² e + π²) (Tsuji et al. 1992), exact for a
/// linear spring but about 1 % off in e for Hertz (LIGGGHTS and YADE rebound at 0.496
/// for e = 0.5).
pub fn tsuji_beta(restitution: f64) -> f64 {
    let l = restitution.ln();
    -l / (l * l + std::f64::consts::PI.powi(2)).sqrt()
}

/// The dashpot ratio β that makes a Hertz impact with the tensile force clipped at zero
/// rebound at exactly `restitution`.
///
/// In units of the peak overlap and the approach speed, the impact is the ODE
/// x'' = −max(0, x^{3/2} + √5 β x^{1/4} x'), independent of size, stiffness and speed, so
/// e(β) is universal: it is found once by integrating that ODE and inverting by bisection.
pub fn calibrated_beta(restitution: f64) -> f64 {
    if restitution >= 1.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    // e(β) decreases monotonically; widen the bracket for very small e.
    while dimensionless_restitution(hi) > restitution && hi < 1e3 {
        hi *= 2.0;
    }
    for _ in 0..45 {
        let mid = 0.5 * (lo + hi);
        if dimensionless_restitution(mid) > restitution {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Coefficient of restitution of the dimensionless damped Hertz impact with ratio β.
fn dimensionless_restitution(beta: f64) -> f64 {
    let c = 5.0_f64.sqrt() * beta;
    let accel = |x: f64, v: f64| {
        if x <= 0.0 {
            0.0
        } else {
            -(x.powf(1.5) + c * x.powf(0.25) * v).max(0.0)
        }
    };
    // Classical RK4; the x^{1/4} singularity at contact limits the order near x = 0,
    // which the small step absorbs (e converges to ~1e-6 at this step: see the tests).
    let h = 5e-5;
    let (mut x, mut v) = (0.0_f64, 1.0_f64);
    for _ in 0..10_000_000 {
        let (k1x, k1v) = (v, accel(x, v));
        let (k2x, k2v) = (
            v + 0.5 * h * k1v,
            accel(x + 0.5 * h * k1x, v + 0.5 * h * k1v),
        );
        let (k3x, k3v) = (
            v + 0.5 * h * k2v,
            accel(x + 0.5 * h * k2x, v + 0.5 * h * k2v),
        );
        let (k4x, k4v) = (v + h * k3v, accel(x + h * k3x, v + h * k3v));
        x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        // Separated: either back at x = 0, or moving apart with the clipped force at 0.
        if v < 0.0 && (x <= 0.0 || accel(x, v) == 0.0) {
            return -v;
        }
    }
    0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_damping_means_full_rebound() {
        assert!((dimensionless_restitution(0.0) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn calibration_inverts_restitution() {
        for e in [0.2, 0.5, 0.9, 0.98] {
            let b = calibrated_beta(e);
            assert!((dimensionless_restitution(b) - e).abs() < 1e-6);
        }
    }

    #[test]
    fn rejects_out_of_range_parameters() {
        assert!(Damping::Viscous { restitution: 1.2 }.check().is_err());
        assert!(Damping::Local { alpha: 1.0 }.check().is_err());
        assert!(Damping::Local { alpha: 0.7 }.check().is_ok());
    }
}
