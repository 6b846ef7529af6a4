//! Conversions between the project's nalgebra vectors and rapier's glam vectors.

use crate::math::Vector;
use rapier3d_f64::math::Vector as RVector;

/// A rapier (glam) vector as a nalgebra vector.
#[inline]
pub(crate) fn to_na(v: RVector) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// A nalgebra vector as a rapier (glam) vector.
#[inline]
pub(crate) fn to_rapier(v: &Vector) -> RVector {
    RVector::new(v.x, v.y, v.z)
}
