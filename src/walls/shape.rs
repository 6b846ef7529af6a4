//! Wall geometries with exact analytic distances: infinite planes, circular platens and
//! the inner surface of a cylinder.

use crate::math::Vector;
use serde::{Deserialize, Serialize};

/// Where a sphere touches a wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallTouch {
    /// Unit normal from the sphere's centre towards the wall.
    pub normal: Vector,
    /// Overlap δ = r − distance (m); negative when apart (then it is the gap).
    pub overlap: f64,
}

/// The geometry of a rigid wall.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum WallShape {
    /// An infinite plane through `point` with unit `normal` pointing into the particles'
    /// side.
    Plane {
        /// A point on the plane (m).
        point: Vector,
        /// Unit normal pointing towards the particles.
        normal: Vector,
    },
    /// A flat circular platen of radius `radius` centred at `centre`, facing along
    /// `normal`: the face of a solid piston that extends without end behind it. Spheres
    /// beyond the rim touch its edge; a sphere whose centre has been driven behind the
    /// face, inside the rim, is still pushed back out along `normal` (overlap > r), so
    /// a platen, like a plane, can never be passed through.
    Disk {
        /// Centre of the disk (m).
        centre: Vector,
        /// Unit normal pointing towards the particles.
        normal: Vector,
        /// Disk radius (m).
        radius: f64,
    },
    /// The inner surface of an infinite circular cylinder: particles live inside it.
    Cylinder {
        /// A point on the axis (m).
        axis_point: Vector,
        /// Unit axis direction.
        axis: Vector,
        /// Inner radius (m).
        radius: f64,
    },
}

impl WallShape {
    /// The signed overlap and contact normal of a sphere of centre `x` (m) and radius
    /// `r` (m). Returns `None` only where no contact is possible (a sphere behind a
    /// platen and outside its rim, or on the axis of a cylinder).
    #[inline]
    pub fn touch(&self, x: &Vector, r: f64) -> Option<WallTouch> {
        match *self {
            WallShape::Plane { point, normal } => Some(WallTouch {
                normal: -normal,
                overlap: r - (x - point).dot(&normal),
            }),
            WallShape::Disk {
                centre,
                normal,
                radius,
            } => {
                let rel = x - centre;
                let h = rel.dot(&normal);
                let lateral = rel - normal * h;
                let s = lateral.norm();
                if h < 0.0 && s > radius {
                    // Behind the piston and outside its rim: nothing to touch.
                    return None;
                }
                if s <= radius {
                    return Some(WallTouch {
                        normal: -normal,
                        overlap: r - h,
                    });
                }
                // Beyond the rim the nearest point of the disk is on its edge.
                let d = rel - lateral * (radius / s);
                let dist = d.norm();
                (dist > 0.0).then(|| WallTouch {
                    normal: -d / dist,
                    overlap: r - dist,
                })
            }
            WallShape::Cylinder {
                axis_point,
                axis,
                radius,
            } => {
                let rel = x - axis_point;
                let radial = rel - axis * rel.dot(&axis);
                let s = radial.norm();
                (s > 0.0).then(|| WallTouch {
                    normal: radial / s,
                    overlap: r + s - radius,
                })
            }
        }
    }

    /// The wall's reference point (plane point, disk centre or axis point), which moves
    /// with it (m).
    pub fn origin(&self) -> Vector {
        match *self {
            WallShape::Plane { point, .. } => point,
            WallShape::Disk { centre, .. } => centre,
            WallShape::Cylinder { axis_point, .. } => axis_point,
        }
    }

    /// Moves the wall rigidly by `dx` (m).
    pub fn translate(&mut self, dx: &Vector) {
        match self {
            WallShape::Plane { point, .. } => *point += dx,
            WallShape::Disk { centre, .. } => *centre += dx,
            WallShape::Cylinder { axis_point, .. } => *axis_point += dx,
        }
    }

    /// Whether a sphere of centre `x` and radius `r` (m) lies entirely beyond the wall's
    /// surface, on the side where particles never are: behind a plane, behind the face
    /// of a platen inside its rim, outside a cylinder. Every wall is solid on that side
    /// and [`Self::touch`] reaches there, with an overlap above r, so such a sphere is
    /// buried in a deep contact that pushes it back out, not lost
    /// ([`DemSolver::buried_in_walls`](crate::DemSolver::buried_in_walls)).
    pub fn is_wholly_beyond(&self, x: &Vector, r: f64) -> bool {
        match *self {
            WallShape::Plane { point, normal } => (x - point).dot(&normal) < -r,
            WallShape::Disk {
                centre,
                normal,
                radius,
            } => {
                let rel = x - centre;
                let h = rel.dot(&normal);
                h < -r && (rel - normal * h).norm() <= radius
            }
            WallShape::Cylinder {
                axis_point,
                axis,
                radius,
            } => {
                let rel = x - axis_point;
                (rel - axis * rel.dot(&axis)).norm() > radius + r
            }
        }
    }

    /// Whether a sphere is entirely on the particles' side of the wall (gap ≥ −`tol`).
    /// Used to reject particles placed outside their container.
    pub fn contains(&self, x: &Vector, r: f64, tol: f64) -> bool {
        match *self {
            WallShape::Plane { point, normal } => (x - point).dot(&normal) >= r - tol,
            WallShape::Cylinder {
                axis_point,
                axis,
                radius,
            } => {
                let rel = x - axis_point;
                (rel - axis * rel.dot(&axis)).norm() <= radius - r + tol
            }
            // A platen bounds nothing beyond its own face.
            WallShape::Disk { .. } => self.touch(x, r).is_none_or(|t| t.overlap <= tol),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_overlap_and_normal() {
        let w = WallShape::Plane {
            point: Vector::zeros(),
            normal: Vector::z(),
        };
        let t = w.touch(&Vector::new(3.0, 1.0, 0.9e-3), 1e-3).unwrap();
        assert!((t.overlap - 0.1e-3).abs() < 1e-15);
        assert_eq!(t.normal, -Vector::z());
    }

    #[test]
    fn cylinder_is_exact() {
        let w = WallShape::Cylinder {
            axis_point: Vector::zeros(),
            axis: Vector::z(),
            radius: 15e-3,
        };
        let x = Vector::new(14e-3 * 0.6, 14e-3 * 0.8, 5.0);
        let t = w.touch(&x, 1.5e-3).unwrap();
        assert!((t.overlap - 0.5e-3).abs() < 1e-15);
        assert!((t.normal - Vector::new(0.6, 0.8, 0.0)).norm() < 1e-15);
        assert!(!w.contains(&x, 1.5e-3, 0.0));
        assert!(w.contains(&x, 0.9e-3, 0.0));
    }

    #[test]
    fn disk_face_and_rim() {
        let w = WallShape::Disk {
            centre: Vector::zeros(),
            normal: Vector::z(),
            radius: 1.0,
        };
        let face = w.touch(&Vector::new(0.5, 0.0, 0.1), 0.2).unwrap();
        assert!((face.overlap - 0.1).abs() < 1e-15);
        let rim = w.touch(&Vector::new(1.3, 0.0, 0.4), 0.6).unwrap();
        assert!((rim.overlap - 0.1).abs() < 1e-12);
        assert!((rim.normal - Vector::new(-0.6, 0.0, -0.8)).norm() < 1e-12);
        assert!(w.touch(&Vector::new(1.5, 0.0, -0.1), 0.2).is_none());
    }

    #[test]
    fn platen_pushes_back_a_centre_driven_behind_its_face() {
        let w = WallShape::Disk {
            centre: Vector::zeros(),
            normal: Vector::z(),
            radius: 1.0,
        };
        let x = Vector::new(0.3, 0.0, -0.05);
        let t = w.touch(&x, 0.2).unwrap();
        assert!((t.overlap - 0.25).abs() < 1e-15);
        assert_eq!(t.normal, -Vector::z());
        assert!(
            !w.is_wholly_beyond(&x, 0.2),
            "only its centre is behind the face"
        );
        assert!(w.is_wholly_beyond(&Vector::new(0.3, 0.0, -0.21), 0.2));
        assert!(
            !w.is_wholly_beyond(&Vector::new(1.3, 0.0, -0.5), 0.2),
            "beside the platen"
        );
    }

    #[test]
    fn a_sphere_is_beyond_a_cylinder_only_when_wholly_outside() {
        let w = WallShape::Cylinder {
            axis_point: Vector::zeros(),
            axis: Vector::z(),
            radius: 1.0,
        };
        let r = 0.1;
        let overlap = |x: f64| w.touch(&Vector::new(x, 0.0, 3.0), r).unwrap().overlap;
        // Centre 0.05 past the surface: overlap 1.5 r, still pushed back inwards.
        assert!((overlap(1.05) - 0.15).abs() < 1e-12);
        assert!(!w.is_wholly_beyond(&Vector::new(1.05, 0.0, 3.0), r));
        assert!(w.is_wholly_beyond(&Vector::new(0.0, -1.11, 3.0), r));
    }
}
