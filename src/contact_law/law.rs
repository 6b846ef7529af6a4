//! The complete Hertz–Mindlin contact law with damping, shared by every solver variant.

use super::damping::Damping;
use super::mindlin;
use crate::math::Vector;
use serde::{Deserialize, Serialize};

/// 2√(5/6): the prefactor of the Tsuji/LIGGGHTS dashpot 2√(5/6) β √(S m*).
const DASHPOT_PREFACTOR: f64 = 2.0 * 0.912_870_929_175_276_9;

/// The properties of one contact, precomputed by the caller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactPair {
    /// Effective Young's modulus E* (Pa).
    pub e_eff: f64,
    /// Effective shear modulus G* (Pa).
    pub g_eff: f64,
    /// Effective radius R* (m); R_i for a flat wall.
    pub r_eff: f64,
    /// Effective (inertial) mass m* (kg); m_i for a wall.
    pub m_eff: f64,
    /// Coulomb friction coefficient μ.
    pub friction: f64,
}

/// The force a contact exerts on its first body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactForce {
    /// Magnitude of the normal force (N), ≥ 0: contacts never pull.
    pub normal: f64,
    /// Total force on the first body (N): −F_n n + F_t.
    pub total: Vector,
    /// The tangential part F_t (N), which alone produces a moment about the centres.
    pub tangential: Vector,
    /// The normal tangent stiffness dF_n/dδ = 2 E* √(R* δ) (N/m) of the Hertz spring,
    /// from which a solver bounds its stable time step (`references.md`).
    pub stiffness: f64,
}

/// Hertz normal force, Mindlin tangential spring with Coulomb cap, and optional viscous
/// dashpots. Stateless apart from the calibrated dashpot ratio: the tangential history
/// belongs to the caller, which keeps it exactly as long as the contact lasts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactLaw {
    /// Viscous dashpot ratio β (0 without viscous damping).
    beta: f64,
}

impl ContactLaw {
    /// Builds the law for a damping model (β is calibrated once here).
    pub fn new(damping: &Damping) -> Self {
        Self {
            beta: damping.viscous_ratio(),
        }
    }

    /// The calibrated dashpot ratio β.
    pub fn beta(&self) -> f64 {
        self.beta
    }

    /// Evaluates the force on body i of a contact with overlap `overlap` > 0 (m), unit
    /// normal `n` from i towards j, and velocity `v_rel` (m/s) of j's surface relative to
    /// i's at the contact point.
    ///
    /// `tangential` is the contact's tangential displacement; `None` means the contact
    /// carries no tangential force (frictionless), and then no history is kept at all.
    ///
    /// Forced inline: the compiler kept it a call from the DEM force loop, whose result
    /// then went back through the stack; reloading it was the loop's hottest
    /// instruction in a profile (13 % of its samples, `docs/benchmarks.md`).
    #[inline(always)]
    pub fn evaluate(
        &self,
        pair: &ContactPair,
        overlap: f64,
        n: &Vector,
        v_rel: &Vector,
        tangential: Option<&mut Vector>,
        dt: f64,
    ) -> ContactForce {
        let sqrt_rd = (pair.r_eff * overlap).sqrt();
        let elastic = 4.0 / 3.0 * pair.e_eff * sqrt_rd * overlap;
        let v_n = v_rel.dot(n);
        let damp = DASHPOT_PREFACTOR * self.beta;
        let s_n = 2.0 * pair.e_eff * sqrt_rd;
        let normal = if damp > 0.0 {
            (elastic - damp * (s_n * pair.m_eff).sqrt() * v_n).max(0.0)
        } else {
            elastic
        };
        let tangential_force = match tangential {
            Some(xi) if pair.friction > 0.0 => {
                let k_t = 8.0 * pair.g_eff * sqrt_rd;
                // Without dashpots, no square root: γ_t is +0 either way.
                let gamma_t = if damp > 0.0 {
                    damp * (k_t * pair.m_eff).sqrt()
                } else {
                    0.0
                };
                let v_t = v_rel - n * v_n;
                mindlin::tangential_force(xi, n, &v_t, dt, k_t, gamma_t, pair.friction * normal)
            }
            _ => Vector::zeros(),
        };
        ContactForce {
            normal,
            total: tangential_force - n * normal,
            tangential: tangential_force,
            stiffness: s_n,
        }
    }
}
