//! A cap on the Verlet skins of fines, for the crowds that a cascade of breakages leaves
//! in one place.
//!
//! With a skin floor (`DemConfig::skin_floor`) a fine of 1 µm gets the skin of a 100 µm
//! grain, so that scattered fines do not force a rebuild every few steps. But a crowd of
//! them, the debris of one contact, then lists every pair within it: 1,181 fines under
//! 10 µm took a list from 16,848 to 481,134 pairs. Capping a fine's skin at c times its
//! radius lists only its real neighbourhood, at the price of the rebuilds the floor
//! removed; so the cap can be kept to the fines that are crowded.

use super::hgrid::{cell_of, key};
use super::KeyHasher;
use crate::math::Vector;
use std::collections::HashMap;
use std::hash::BuildHasherDefault;

/// Side of the crowd cubes in thinnest fine skins. A fine lists the fines whose surfaces
/// come within about twice its skin of its own, so most of them lie in its cube and the
/// 26 around it: its neighbourhood, a cube 6 skins wide.
const CUBE_IN_SKINS: f64 = 2.0;

/// A cap on the Verlet skins of fines (see `DemConfig::skin_cap` and
/// `DemConfig::skin_cap_crowd`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SkinCap {
    /// Largest skin as a multiple of the particle's own radius; 0 sets no cap. The
    /// particles whose skin exceeds it are the fines.
    pub factor: f64,
    /// The cap applies only to fines with more than this many fines in their
    /// neighbourhood (their cube, of side twice the thinnest fine skin, and the 26
    /// around it); 0 applies it to every fine.
    pub crowd: usize,
}

impl SkinCap {
    /// Caps the skins (m) of the fines it applies to, in place, and returns how many it
    /// capped. The lists stay exact with any skins; only their length and how soon some
    /// particle uses up its skin change.
    pub fn apply(&self, position: &[Vector], radius: &[f64], skin: &mut [f64]) -> usize {
        if self.factor <= 0.0 {
            return 0;
        }
        let is_fine = |i: usize| skin[i] > self.factor * radius[i];
        let fines: Vec<usize> = (0..skin.len()).filter(|&i| is_fine(i)).collect();
        let crowded: Vec<usize> = if self.crowd == 0 {
            fines
        } else {
            self.crowded(&fines, position, skin)
        };
        for &i in &crowded {
            skin[i] = self.capped(radius[i], skin[i]);
        }
        crowded.len()
    }

    /// The skin `s` (m) of a particle of radius `r` (m) with the cap applied to it, as
    /// to a crowded fine: at most `factor` × r, unchanged without a cap.
    pub fn capped(&self, r: f64, s: f64) -> f64 {
        if self.factor > 0.0 {
            s.min(self.factor * r)
        } else {
            s
        }
    }

    /// The fines with more than `crowd` fines (themselves included) in their
    /// neighbourhood.
    fn crowded(&self, fines: &[usize], position: &[Vector], skin: &[f64]) -> Vec<usize> {
        let thinnest = fines.iter().map(|&i| skin[i]).fold(f64::INFINITY, f64::min);
        if fines.len() <= self.crowd || !thinnest.is_finite() {
            return Vec::new();
        }
        let side = CUBE_IN_SKINS * thinnest;
        let cube = |i: usize| position[i].map(|x| cell_of(x, side));
        // Far cubes may share a key (21 bits an axis); a shared key only counts two
        // places as one crowd, which changes the lists' length, never their exactness.
        let mut count: HashMap<u64, usize, BuildHasherDefault<KeyHasher>> = HashMap::default();
        for &i in fines {
            let c = cube(i);
            *count.entry(key(c.x, c.y, c.z)).or_default() += 1;
        }
        let neighbourhood = |i: usize| {
            let c = cube(i);
            let mut n = 0;
            for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let k = key(c.x + dx, c.y + dy, c.z + dz);
                        n += count.get(&k).copied().unwrap_or(0);
                    }
                }
            }
            n
        };
        fines
            .iter()
            .copied()
            .filter(|&i| neighbourhood(i) > self.crowd)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` fines of radius 1 µm and skin 10 µm, `spacing` apart on a line along x.
    fn line(n: usize, spacing: f64) -> (Vec<Vector>, Vec<f64>, Vec<f64>) {
        let position = (0..n)
            .map(|k| Vector::new(k as f64 * spacing + 1e-7, 1e-7, 1e-7))
            .collect();
        (position, vec![1e-6; n], vec![1e-5; n])
    }

    #[test]
    fn only_fines_in_a_crowd_are_capped() {
        // Cubes of 20 µm: 8 fines 5 µm apart are each other's neighbours, 8 fines
        // 100 µm apart are not.
        let (mut x, mut r, mut s) = line(8, 5e-6);
        let (far_x, far_r, far_s) = line(8, 1e-4);
        x.extend(far_x.iter().map(|p| p + Vector::new(0.0, 1e-3, 0.0)));
        r.extend(far_r);
        s.extend(far_s);
        // A grain whose skin is within the cap is no fine and is left alone.
        x.push(Vector::new(2e-5, 2e-5, 2e-5));
        r.push(1e-3);
        s.push(1e-5);
        let cap = SkinCap {
            factor: 1.0,
            crowd: 4,
        };
        assert_eq!(cap.apply(&x, &r, &mut s), 8);
        assert!(s[..8].iter().all(|&v| v == 1e-6), "{:?}", &s[..8]);
        assert!(s[8..].iter().all(|&v| v == 1e-5), "{:?}", &s[8..]);

        let mut all = vec![1e-5; 17];
        let every = SkinCap { crowd: 0, ..cap };
        assert_eq!(every.apply(&x, &r, &mut all), 16);
        let none = SkinCap { factor: 0.0, ..cap };
        assert_eq!(none.apply(&x, &r, &mut s.clone()), 0);
    }
}
