//! The impact scene through the rapier variants (`rapier-hertz`, `rapier-native`): the
//! same setup and the same summary as [`run_impact`](super::run_impact), with the
//! spheres as [`CrushableGrains`] in a rapier world and each plane wall as a half-space
//! collider on a fixed or velocity-driven kinematic body.

use super::error::SceneError;
use super::impact::{
    check_contained, check_impacts_describable, close_open_episodes, outcomes, track_contacts,
    ContactEpisode, ImpactSummary, Open, WallOutcome, FINITE_CHECK_INTERVAL,
};
use crate::contacts::{ContactRecord, ContactSource, Partner};
use crate::math::{Matrix, Vector};
use crate::rapier::convert::to_rapier;
use crate::rapier::{ContactMode, CrushableGrains, GrainsConfig};
use crate::scenario::ImpactSetup;
use crate::solver::DemConfig;
use crate::stress::{octahedral_shear, particle_stresses, Lever};
use crate::walls::WallShape;
use rapier3d_f64::dynamics::RigidBodyBuilder;
use rapier3d_f64::geometry::{ColliderBuilder, ColliderHandle};
use rapier3d_f64::pipeline::PhysicsWorld;
use std::collections::HashMap;

/// The grains' contacts with their walls numbered as in the scenario.
struct ScenarioWalls<'a> {
    grains: &'a CrushableGrains,
    /// Scenario wall index of each collider.
    wall_of: &'a HashMap<ColliderHandle, usize>,
}

impl ContactSource for ScenarioWalls<'_> {
    fn for_each_contact(&self, f: &mut dyn FnMut(&ContactRecord)) {
        for c in self.grains.contacts() {
            let partner = match c.partner {
                Partner::Wall(k) => match self
                    .grains
                    .other_collider(k)
                    .and_then(|h| self.wall_of.get(&h))
                {
                    Some(&w) => Partner::Wall(w),
                    None => continue,
                },
                p => p,
            };
            f(&ContactRecord { partner, ..*c });
        }
    }
}

/// Runs an impact setup through a rapier variant. Only plane walls are available (a
/// rapier half-space); the scenario validation rejects the others for these solvers.
/// The same errors as [`run_impact`](super::run_impact)'s stop the run.
pub fn run_impact_rapier(
    setup: &ImpactSetup,
    config: DemConfig,
    mode: ContactMode,
) -> Result<ImpactSummary, SceneError> {
    check_impacts_describable(setup)?;
    let mut world = PhysicsWorld::new();
    world.gravity = to_rapier(&config.gravity);
    let mut grains = CrushableGrains::new(
        setup.materials.clone(),
        GrainsConfig::from_dem(&config, mode),
        None,
        0,
    );
    let mut wall_of = HashMap::new();
    for (w, wall) in setup.walls.iter().enumerate() {
        let WallShape::Plane { point, normal } = wall.shape else {
            return Err(SceneError::Unstable(format!(
                "walls[{w}]: only plane walls are available with the rapier solvers"
            )));
        };
        let body = if wall.velocity == Vector::zeros() {
            RigidBodyBuilder::fixed()
        } else {
            RigidBodyBuilder::kinematic_velocity_based().linvel(to_rapier(&wall.velocity))
        };
        let body = world.insert_body(body.translation(to_rapier(&point)));
        let shape = ColliderBuilder::halfspace(nalgebra::Unit::new_unchecked(to_rapier(&normal)))
            .friction(wall.friction);
        let collider = world.insert_collider(shape, Some(body));
        grains.set_collider_material(collider, wall.material);
        wall_of.insert(collider, w);
    }
    for s in &setup.spheres {
        grains.insert_grain(&mut world, *s);
    }
    let ke0 = grains.particles().kinetic_energy();
    let (mut episodes, mut open): (Vec<ContactEpisode>, HashMap<(usize, Partner), Open>) =
        (Vec::new(), HashMap::new());
    let mut stresses: Vec<Matrix> = Vec::new();
    let mut max_q = vec![0.0_f64; setup.spheres.len()];
    let mut max_wall_force = vec![0.0_f64; setup.walls.len()];
    let mut wall_force = vec![Vector::zeros(); setup.walls.len()];
    let mut steps = 0_u64;
    let mut reductions = 0_u64;
    while grains.time() < setup.duration {
        grains.step(&mut world, &(), &());
        steps += 1;
        if grains
            .enforce_stability(&mut world)
            .map_err(SceneError::Unstable)?
            .is_some()
        {
            reductions += 1;
        }
        let contacts = ScenarioWalls {
            grains: &grains,
            wall_of: &wall_of,
        };
        wall_force.fill(Vector::zeros());
        contacts.for_each_contact(&mut |c| {
            if let Partner::Wall(w) = c.partner {
                wall_force[w] -= c.force;
            }
        });
        for (m, f) in max_wall_force.iter_mut().zip(&wall_force) {
            *m = m.max(f.norm());
        }
        if steps % FINITE_CHECK_INTERVAL == 0 {
            check_finite(&grains)?;
        }
        let dt = world.integration_parameters.dt;
        track_contacts(
            (grains.time(), dt),
            grains.particles(),
            &contacts,
            &|w| setup.walls[w].velocity,
            &mut episodes,
            &mut open,
        );
        particle_stresses(
            grains.particles(),
            &contacts,
            Lever::default(),
            &mut stresses,
        );
        for (q, s) in max_q.iter_mut().zip(&stresses) {
            *q = q.max(octahedral_shear(s));
        }
    }
    check_finite(&grains)?;
    check_contained(
        grains.particles(),
        setup.walls.iter().map(|w| {
            let mut shape = w.shape;
            shape.translate(&(w.velocity * grains.time()));
            shape
        }),
        grains.time(),
    )?;
    close_open_episodes(&mut episodes, &open, grains.time());
    let p = grains.particles();
    Ok(ImpactSummary {
        time_step: world.integration_parameters.dt,
        steps,
        contacts: episodes,
        particles: outcomes(p, &max_q),
        walls: wall_force
            .iter()
            .zip(max_wall_force)
            .map(|(f, max_force)| WallOutcome {
                final_force: (*f).into(),
                max_force,
            })
            .collect(),
        kinetic_energy: [ke0, p.kinetic_energy()],
        time_step_reductions: reductions,
    })
}

fn check_finite(grains: &CrushableGrains) -> Result<(), SceneError> {
    grains
        .particles()
        .check_finite(grains.time())
        .map_err(SceneError::Unstable)
}
