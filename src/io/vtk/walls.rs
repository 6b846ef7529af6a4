//! The walls of one instant as surfaces: a platen as a flat disk, the cell's cylinder
//! as a tube and a plane as a square, so the platen's travel and the container show
//! beside the particles. The cylinder and the plane are infinite; they are drawn over
//! the region the particles and platens occupy.

use super::polydata::{CellKind, Field, Polydata};
use crate::io::VtkEncoding;
use crate::math::Vector;
use crate::scene::SceneError;
use crate::walls::{Wall, WallShape};
use std::path::Path;

/// Polygons per circle: a 30 mm cell drawn with 64 sides misses the circle by
/// 1 − cos(π/64) = 0.12 % of its radius, below a pixel at any usual zoom.
const SIDES: usize = 64;

/// The walls of one frame as polygons.
#[derive(Clone, Debug, PartialEq)]
pub struct WallFrame {
    data: Polydata,
}

impl WallFrame {
    /// The surfaces of `walls`, infinite ones drawn over the box `bounds` (m, lower
    /// and upper corners: the particles' extent, say). Cell fields: `wall` (the wall's
    /// index) and `force` (N, the total force the particles exerted on that wall in
    /// the last step).
    pub fn of(walls: &[Wall], bounds: [Vector; 2]) -> Self {
        let mut data = Polydata::new(CellKind::Polygons);
        let (mut index, mut force) = (Vec::new(), Vec::new());
        let disks: Vec<Vector> = walls
            .iter()
            .filter_map(|w| match w.shape {
                WallShape::Disk { centre, .. } => Some(centre),
                _ => None,
            })
            .collect();
        for (k, wall) in walls.iter().enumerate() {
            let before = data.cells.len();
            match wall.shape {
                WallShape::Disk {
                    centre,
                    normal,
                    radius,
                } => disk(&mut data, centre, normal, radius),
                WallShape::Cylinder {
                    axis_point,
                    axis,
                    radius,
                } => {
                    let span = axial_span(axis_point, axis, bounds, &disks);
                    tube(&mut data, axis_point, axis, radius, span);
                }
                WallShape::Plane { point, normal } => square(&mut data, point, normal, bounds),
            }
            let added = data.cells.len() - before;
            index.extend(std::iter::repeat_n(k as f64, added));
            force.extend(std::iter::repeat_n(wall.force, added));
        }
        data.cell_data = vec![
            Field::Scalars("wall", index),
            Field::Vectors("force", force),
        ];
        Self { data }
    }

    /// Writes the walls as a legacy-VTK file in `encoding`.
    pub fn write_vtk(&self, path: &Path, encoding: VtkEncoding) -> Result<(), SceneError> {
        self.data.write(path, "rapier-crush walls", encoding)
    }
}

/// Two unit vectors that make a right-handed frame with the unit vector `n`.
fn basis(n: Vector) -> (Vector, Vector) {
    // Cross with the coordinate axis least aligned with n, so the product is never small.
    let a = n.abs();
    let e = if a.x <= a.y && a.x <= a.z {
        Vector::x()
    } else if a.y <= a.z {
        Vector::y()
    } else {
        Vector::z()
    };
    let u = n.cross(&e).normalize();
    (u, n.cross(&u))
}

/// The point at angle 2π s / SIDES on the circle of `radius` about `centre` in the
/// plane of the basis `(u, v)`.
fn on_circle(centre: Vector, (u, v): (Vector, Vector), radius: f64, s: usize) -> Vector {
    let a = std::f64::consts::TAU * s as f64 / SIDES as f64;
    centre + (u * a.cos() + v * a.sin()) * radius
}

fn disk(data: &mut Polydata, centre: Vector, normal: Vector, radius: f64) {
    let (k, frame) = (data.points.len(), basis(normal));
    data.points
        .extend((0..SIDES).map(|s| on_circle(centre, frame, radius, s)));
    data.cells.push((k..k + SIDES).collect());
}

/// The range of axial coordinates (m, from `axis_point` along `axis`) that the box
/// `bounds` and the platens' centres `disks` cover.
fn axial_span(axis_point: Vector, axis: Vector, bounds: [Vector; 2], disks: &[Vector]) -> [f64; 2] {
    let [lo, hi] = bounds;
    let corners = (0..8).map(|c| {
        Vector::new(
            if c & 1 == 0 { lo.x } else { hi.x },
            if c & 2 == 0 { lo.y } else { hi.y },
            if c & 4 == 0 { lo.z } else { hi.z },
        )
    });
    corners
        .chain(disks.iter().copied())
        .map(|x| (x - axis_point).dot(&axis))
        .fold([f64::INFINITY, f64::NEG_INFINITY], |[a, b], t| {
            [a.min(t), b.max(t)]
        })
}

fn tube(data: &mut Polydata, axis_point: Vector, axis: Vector, radius: f64, [a, b]: [f64; 2]) {
    let (k, frame) = (data.points.len(), basis(axis));
    for t in [a, b] {
        let c = axis_point + axis * t;
        data.points
            .extend((0..SIDES).map(|s| on_circle(c, frame, radius, s)));
    }
    for s in 0..SIDES {
        let t = (s + 1) % SIDES;
        data.cells
            .push(vec![k + s, k + t, k + SIDES + t, k + SIDES + s]);
    }
}

fn square(data: &mut Polydata, point: Vector, normal: Vector, [lo, hi]: [Vector; 2]) {
    let middle = (lo + hi) * 0.5;
    let centre = middle - normal * (middle - point).dot(&normal);
    let half = 0.5 * (hi - lo).norm();
    let (u, v) = basis(normal);
    let k = data.points.len();
    for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
        data.points.push(centre + (u * a + v * b) * half);
    }
    data.cells.push((k..k + 4).collect());
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The oedometer's three walls: each disk's ring lies in its plane at the rim,
    /// the tube runs from the floor to the platen at the cell's radius, and each
    /// polygon carries its wall's index and force.
    #[test]
    fn an_oedometer_cell_is_two_rings_and_a_tube_between_them() {
        let (r, h) = (15e-3, 20e-3);
        let mut platen = Wall::new(WallShape::Disk {
            centre: Vector::new(0.0, 0.0, h),
            normal: -Vector::z(),
            radius: r,
        });
        platen.force = Vector::new(0.0, 0.0, 700.0);
        let walls = [
            Wall::new(WallShape::Disk {
                centre: Vector::zeros(),
                normal: Vector::z(),
                radius: r,
            }),
            platen,
            Wall::new(WallShape::Cylinder {
                axis_point: Vector::zeros(),
                axis: Vector::z(),
                radius: r,
            }),
        ];
        let inside = [Vector::new(-r, -r, 1e-3), Vector::new(r, r, 0.8 * h)];
        let frame = WallFrame::of(&walls, inside);
        let d = &frame.data;
        assert_eq!(d.cells.len(), 2 + SIDES);
        for (k, z) in [(0, 0.0), (1, h)] {
            for &i in &d.cells[k] {
                let p = d.points[i];
                assert!((p.z - z).abs() < 1e-15 && (p.xy().norm() - r).abs() < 1e-15);
            }
        }
        let tube_z: Vec<f64> = d.cells[2..]
            .iter()
            .flatten()
            .map(|&i| d.points[i].z)
            .collect();
        let (lo, hi) = tube_z
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &z| (a.min(z), b.max(z)));
        assert_eq!((lo, hi), (0.0, h));
        let [Field::Scalars(_, index), Field::Vectors(_, force)] = &d.cell_data[..] else {
            panic!("fields {:?}", d.cell_data);
        };
        assert_eq!(&index[..3], &[0.0, 1.0, 2.0]);
        assert_eq!(force[1], Vector::new(0.0, 0.0, 700.0));
    }

    #[test]
    fn a_plane_is_a_square_through_its_point_covering_the_bounds() {
        let walls = [Wall::new(WallShape::Plane {
            point: Vector::new(0.0, 0.0, -1.0),
            normal: Vector::z(),
        })];
        let frame = WallFrame::of(&walls, [Vector::repeat(-1.0), Vector::repeat(1.0)]);
        for &i in &frame.data.cells[0] {
            let p = frame.data.points[i];
            assert!((p.z + 1.0).abs() < 1e-15);
            assert!(p.x.abs() >= 1.0 - 1e-12 && p.y.abs() >= 1.0 - 1e-12);
        }
    }
}
