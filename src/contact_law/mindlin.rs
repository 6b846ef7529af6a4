//! Mindlin's tangential contact: an incremental elastic spring of stiffness
//! k_t = 8 G* √(R* δ), capped by Coulomb friction μ F_n.

use crate::math::Vector;

/// Where the spring ξ of the pair (`first`, `second`) of particle ids is kept, and
/// the sign that turns the kept vector into this pair's ξ: ξ is the second particle's
/// displacement relative to the first, so one contact's spring is kept once, for
/// (smaller id, larger id), and is −ξ when the pair is listed the other way round (as a
/// renumbering — the spatial sort, a breakage's swap-remove — can list it).
pub(crate) fn spring_key(first: u64, second: u64) -> ((u64, u64), f64) {
    if first <= second {
        ((first, second), 1.0)
    } else {
        ((second, first), -1.0)
    }
}

/// Tangent tangential stiffness k_t = 8 G* √(R* δ) (N/m) for effective shear modulus G*
/// (Pa), effective radius R* (m) and overlap δ (m).
#[inline]
pub fn tangential_stiffness(g_eff: f64, r_eff: f64, overlap: f64) -> f64 {
    8.0 * g_eff * (r_eff * overlap).sqrt()
}

/// Advances the tangential displacement `xi` (m) of one contact by one step and returns
/// the tangential force on the first body (N).
///
/// * `xi` is first rotated into the current tangent plane (normal `n`, unit) keeping its
///   length, since the contact frame turns with the bodies;
/// * it then grows by `v_t dt`, `v_t` being the tangential velocity of the second body
///   relative to the first at the contact (m/s);
/// * the force F_t = k_t ξ + γ_t v_t is capped at `coulomb_cap` = μ F_n; when it slides,
///   ξ is reset to the value consistent with the capped force, so that the spring never
///   stores more than friction allows.
#[inline]
pub fn tangential_force(
    xi: &mut Vector,
    n: &Vector,
    v_t: &Vector,
    dt: f64,
    k_t: f64,
    gamma_t: f64,
    coulomb_cap: f64,
) -> Vector {
    let len2 = xi.norm_squared();
    if len2 > 0.0 {
        let projected = *xi - *n * xi.dot(n);
        let p2 = projected.norm_squared();
        *xi = if p2 > 0.0 {
            projected * (len2 / p2).sqrt()
        } else {
            Vector::zeros()
        };
    }
    *xi += *v_t * dt;
    let f = *xi * k_t + *v_t * gamma_t;
    let f2 = f.norm_squared();
    if f2 > coulomb_cap * coulomb_cap {
        let f = if f2 > 0.0 {
            f * (coulomb_cap / f2.sqrt())
        } else {
            f
        };
        *xi = if k_t > 0.0 {
            (f - *v_t * gamma_t) / k_t
        } else {
            Vector::zeros()
        };
        f
    } else {
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_preserves_length_and_lies_in_plane() {
        let mut xi = Vector::new(1e-6, 0.0, 1e-6);
        let n = Vector::z();
        let f = tangential_force(&mut xi, &n, &Vector::zeros(), 1e-7, 1e6, 0.0, 1e9);
        assert!((xi.norm() - 2f64.sqrt() * 1e-6).abs() < 1e-18);
        assert!(xi.z.abs() < 1e-20);
        assert!((f.norm() - 1e6 * xi.norm()).abs() < 1e-9);
    }

    #[test]
    fn sliding_caps_force_and_spring() {
        let mut xi = Vector::zeros();
        let n = Vector::z();
        let v = Vector::new(1.0, 0.0, 0.0);
        let f = tangential_force(&mut xi, &n, &v, 1e-3, 1e6, 0.0, 2.0);
        assert!((f.norm() - 2.0).abs() < 1e-12);
        assert!((xi.norm() * 1e6 - 2.0).abs() < 1e-9);
    }
}
