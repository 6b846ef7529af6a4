//! How a broken sphere is replaced: 2, 3 or 4 equal, overlapping spheres inside it,
//! aligned with its principal stresses (paper Figs 4 and 14).

use crate::math::Vector;
use crate::stress::PrincipalStress;
use serde::{Deserialize, Serialize};

/// Number of fragments and their arrangement.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mechanism {
    /// Two fragments on the minor principal axis (Fig. 4).
    Split2,
    /// Three fragments, trilateral (Fig. 14a): one towards σ₁, the other two on a line
    /// parallel to σ₃, all at equal distance from the centre and from each other.
    Trilateral3,
    /// Four fragments, quadrilateral (Fig. 14b): on the ±σ₁ and ±σ₃ axes.
    Quadrilateral4,
}

impl Mechanism {
    /// The mechanism for a fragment count; `None` unless 2, 3 or 4.
    pub fn from_count(n: u32) -> Option<Self> {
        match n {
            2 => Some(Mechanism::Split2),
            3 => Some(Mechanism::Trilateral3),
            4 => Some(Mechanism::Quadrilateral4),
            _ => None,
        }
    }

    /// Number of fragments n.
    pub fn count(&self) -> usize {
        match self {
            Mechanism::Split2 => 2,
            Mechanism::Trilateral3 => 3,
            Mechanism::Quadrilateral4 => 4,
        }
    }

    /// Fragment radius r n^{−1/3}, which conserves volume (m).
    pub fn fragment_radius(&self, parent_radius: f64) -> f64 {
        parent_radius * (self.count() as f64).powf(-1.0 / 3.0)
    }

    /// Offsets of the fragment centres from the parent's centre (m). Each fragment touches
    /// the parent's surface from inside (offset = r − r_f), and the offsets sum to zero,
    /// so the centre of mass and the linear momentum do not change.
    pub fn offsets(&self, parent_radius: f64, principal: &PrincipalStress) -> Vec<Vector> {
        let a = parent_radius - self.fragment_radius(parent_radius);
        let (major, minor) = (principal.directions[0], principal.directions[2]);
        match self {
            Mechanism::Split2 => vec![minor * a, -minor * a],
            Mechanism::Trilateral3 => {
                let s = 0.5 * 3f64.sqrt();
                vec![
                    major * a,
                    (-major * 0.5 + minor * s) * a,
                    (-major * 0.5 - minor * s) * a,
                ]
            }
            Mechanism::Quadrilateral4 => vec![major * a, -major * a, minor * a, -minor * a],
        }
    }

    /// The largest overlap between two fragments as a fraction of the parent radius, the
    /// source of the paper's pressure spike: 2 r_f − (closest centre distance).
    pub fn max_overlap_fraction(&self) -> f64 {
        let p = PrincipalStress {
            values: [3.0, 2.0, 1.0],
            directions: [Vector::x(), Vector::y(), Vector::z()],
        };
        let x = self.offsets(1.0, &p);
        let rf = self.fragment_radius(1.0);
        let mut worst = 0.0_f64;
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                worst = worst.max(2.0 * rf - (x[i] - x[j]).norm());
            }
        }
        worst
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tilted() -> PrincipalStress {
        // An orthonormal frame rotated away from the axes.
        let e1 = Vector::new(1.0, 2.0, 2.0) / 3.0;
        let e2 = Vector::new(2.0, 1.0, -2.0) / 3.0;
        let e3 = e1.cross(&e2);
        PrincipalStress {
            values: [5.0, 1.0, -1.0],
            directions: [e1, e2, e3],
        }
    }

    #[test]
    fn fragments_conserve_volume_and_stay_inside() {
        let r = 1.3e-3;
        for m in [
            Mechanism::Split2,
            Mechanism::Trilateral3,
            Mechanism::Quadrilateral4,
        ] {
            let rf = m.fragment_radius(r);
            let n = m.count() as f64;
            assert!((n * rf.powi(3) / r.powi(3) - 1.0).abs() < 1e-14);
            let x = m.offsets(r, &tilted());
            assert_eq!(x.len(), m.count());
            for o in &x {
                assert!(
                    o.norm() + rf <= r * (1.0 + 1e-14),
                    "{m:?}: outside by {}",
                    o.norm() + rf - r
                );
            }
            let sum: Vector = x.iter().sum();
            assert!(
                sum.norm() < 1e-18,
                "{m:?}: centre of mass moves by {}",
                sum.norm()
            );
        }
    }

    #[test]
    fn largest_sibling_overlaps_match_the_geometry() {
        // Two fragments: 2 r_f − 2 (r − r_f) with r_f = 2^{-1/3} r.
        let rf = 2f64.powf(-1.0 / 3.0);
        assert!((Mechanism::Split2.max_overlap_fraction() - (4.0 * rf - 2.0)).abs() < 1e-14);
        // Three: neighbours at √3 (r − r_f); four: at √2 (r − r_f).
        let rf3 = 3f64.powf(-1.0 / 3.0);
        assert!(
            (Mechanism::Trilateral3.max_overlap_fraction()
                - (2.0 * rf3 - 3f64.sqrt() * (1.0 - rf3)))
                .abs()
                < 1e-14
        );
        let rf4 = 4f64.powf(-1.0 / 3.0);
        assert!(
            (Mechanism::Quadrilateral4.max_overlap_fraction()
                - (2.0 * rf4 - 2f64.sqrt() * (1.0 - rf4)))
                .abs()
                < 1e-14
        );
    }

    #[test]
    fn fragments_align_with_principal_axes() {
        let p = tilted();
        let x = Mechanism::Split2.offsets(1.0, &p);
        assert!((x[0].normalize().dot(&p.directions[2]).abs() - 1.0).abs() < 1e-14);
        // Trilateral and quadrilateral fragments lie in the σ₁–σ₃ plane.
        for m in [Mechanism::Trilateral3, Mechanism::Quadrilateral4] {
            for o in m.offsets(1.0, &p) {
                assert!(o.dot(&p.directions[1]).abs() < 1e-15, "{m:?}");
            }
        }
        let t = Mechanism::Trilateral3.offsets(1.0, &p);
        assert!((t[0].normalize().dot(&p.directions[0]) - 1.0).abs() < 1e-14);
        assert!(((t[1] - t[2]).normalize().dot(&p.directions[2]).abs() - 1.0).abs() < 1e-14);
        let d01 = (t[0] - t[1]).norm();
        assert!(
            ((t[1] - t[2]).norm() / d01 - 1.0).abs() < 1e-14,
            "equilateral"
        );
    }
}
