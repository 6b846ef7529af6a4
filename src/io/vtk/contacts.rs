//! The contact network of one instant: a line per contact, from the particle's centre
//! to its partner's (another particle) or to the contact point (a wall), carrying the
//! normal and tangential force. Coloured or tubed by `normal_force` in ParaView, it
//! shows the force chains that carry the platen's load, and the grains that break
//! where they concentrate (the paper's Section 3).

use super::polydata::{CellKind, Field, Polydata};
use crate::contacts::{ContactSource, Partner};
use crate::io::VtkEncoding;
use crate::math::Vector;
use crate::scene::SceneError;
use std::path::Path;

/// The contacts of one frame, read through the [`ContactSource`] interface, so any
/// solver variant can write them.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactNetwork {
    data: Polydata,
}

impl ContactNetwork {
    /// Every active contact of `contacts`, whose records index `positions` (particle
    /// centres, m; a record of a particle past its end, left from a store before a
    /// breakage, is skipped). Cell fields: `normal_force` (N, compressive positive: −F·n of the
    /// force F on the first particle along the normal n towards its partner),
    /// `tangential_force` (N, |F − (F·n) n|), `overlap` (m), `wall` (the wall's index,
    /// −1 for a particle pair) and `force` (N, the vector F).
    pub fn of(positions: &[Vector], contacts: &dyn ContactSource) -> Self {
        let mut data = Polydata::new(CellKind::Lines);
        let (mut normal, mut tangential, mut overlap, mut wall, mut force) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        // The particles' centres are the first points, shared by all their contacts; a
        // wall contact adds its contact point.
        let n = positions.len();
        data.points = positions.to_vec();
        contacts.for_each_contact(&mut |c| {
            let (end, w) = match c.partner {
                _ if c.particle >= n => return,
                Partner::Particle(j) if j < n => (j, -1.0),
                Partner::Particle(_) => return,
                Partner::Wall(k) => {
                    data.points.push(c.point);
                    (data.points.len() - 1, k as f64)
                }
            };
            data.cells.push(vec![c.particle, end]);
            let f_n = c.force.dot(&c.normal);
            normal.push(-f_n);
            tangential.push((c.force - c.normal * f_n).norm());
            overlap.push(c.overlap);
            wall.push(w);
            force.push(c.force);
        });
        data.cell_data = vec![
            Field::Scalars("normal_force", normal),
            Field::Scalars("tangential_force", tangential),
            Field::Scalars("overlap", overlap),
            Field::Scalars("wall", wall),
            Field::Vectors("force", force),
        ];
        Self { data }
    }

    /// How many contacts the network holds.
    pub fn len(&self) -> usize {
        self.data.cells.len()
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.data.cells.is_empty()
    }

    /// Writes the network as a legacy-VTK file in `encoding`.
    pub fn write_vtk(&self, path: &Path, encoding: VtkEncoding) -> Result<(), SceneError> {
        self.data.write(path, "rapier-crush contacts", encoding)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contacts::ContactRecord;

    /// Two grains pressed together and onto a floor: a pair line between the centres
    /// and a wall line to the contact point, with the pair's force split into its
    /// normal and tangential parts.
    #[test]
    fn pair_and_wall_contacts_become_lines_with_their_forces() {
        let positions = [Vector::new(0.0, 0.0, 1e-3), Vector::new(0.0, 0.0, 3e-3)];
        let up = Vector::z();
        let contacts = vec![
            ContactRecord {
                particle: 0,
                partner: Partner::Particle(1),
                point: Vector::new(0.0, 0.0, 2e-3),
                normal: up,
                overlap: 1e-6,
                force: Vector::new(3.0, 0.0, -4.0),
            },
            ContactRecord {
                particle: 0,
                partner: Partner::Wall(2),
                point: Vector::zeros(),
                normal: -up,
                overlap: 2e-6,
                force: Vector::new(0.0, 0.0, 9.0),
            },
        ];
        let net = ContactNetwork::of(&positions, &contacts);
        assert_eq!(net.len(), 2);
        assert_eq!(
            net.data.points,
            [positions[0], positions[1], Vector::zeros()]
        );
        assert_eq!(net.data.cells, vec![vec![0, 1], vec![0, 2]]);
        let scalars = |name: &str| match net
            .data
            .cell_data
            .iter()
            .find(|f| matches!(f, Field::Scalars(n, _) if *n == name))
        {
            Some(Field::Scalars(_, v)) => v.clone(),
            _ => panic!("no field {name}"),
        };
        assert_eq!(scalars("normal_force"), vec![4.0, 9.0]);
        assert_eq!(scalars("tangential_force"), vec![3.0, 0.0]);
        assert_eq!(scalars("overlap"), vec![1e-6, 2e-6]);
        assert_eq!(scalars("wall"), vec![-1.0, 2.0]);
    }
}
