//! The Verlet skin each particle gets when its pairs are listed: a base skin from its
//! radius, widened for a fast particle so that it lasts some steps at its speed.

use crate::math::Vector;
use serde::{Deserialize, Serialize};

/// Largest skin of a fast particle, as a multiple of its base skin: wider, a fragment
/// in flight would list more candidates than the rebuilds it saves.
const MAX_SKIN_GROWTH: f64 = 10.0;

/// The skin rule of one list build (see `DemConfig::skin_fraction`, `skin_steps` and
/// `skin_floor`): s = clamp(|v| × `reach`, b, 10 b) with the base skin
/// b = `fraction` × clamp(r, `lo`, `hi`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SkinRule {
    /// Base skin as a fraction of the clamped radius.
    pub fraction: f64,
    /// Smallest radius the base skin is taken of (m).
    pub lo: f64,
    /// Largest radius the base skin is taken of (m).
    pub hi: f64,
    /// Time a fast particle's skin should last at its speed (s).
    pub reach: f64,
}

impl SkinRule {
    /// The skin (m) of a particle of radius `r` (m) moving at `v` (m/s).
    #[inline]
    pub fn skin(&self, r: f64, v: &Vector) -> f64 {
        let base = self.fraction * r.max(self.lo).min(self.hi);
        (v.norm() * self.reach)
            .max(base)
            .min(MAX_SKIN_GROWTH * base)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fast_particle_gets_the_skin_of_its_reach_within_ten_base_skins() {
        let rule = SkinRule {
            fraction: 0.1,
            lo: 1e-4,
            hi: 4e-4,
            reach: 1e-5,
        };
        // At rest: the base skin, of the radius clamped to [lo, hi].
        assert_eq!(rule.skin(2e-4, &Vector::zeros()), 0.1 * 2e-4);
        assert_eq!(rule.skin(1e-6, &Vector::zeros()), 0.1 * 1e-4);
        assert_eq!(rule.skin(1e-3, &Vector::zeros()), 0.1 * 4e-4);
        // Moving: the distance covered in `reach`, then at most ten base skins.
        let v = Vector::new(3.0, 0.0, 4.0);
        assert!((rule.skin(2e-4, &v) - 5e-5).abs() < 1e-18);
        assert_eq!(rule.skin(2e-4, &(v * 100.0)), MAX_SKIN_GROWTH * 0.1 * 2e-4);
    }
}
