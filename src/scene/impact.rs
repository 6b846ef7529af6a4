//! The impact scene: spheres and walls run for a fixed time, with every contact episode
//! recorded (duration, peak overlap, peak normal force) and each particle's peak
//! octahedral shear stress.

use super::error::SceneError;
use crate::contacts::{ContactSource, Partner};
use crate::math::{Matrix, Vector};
use crate::particles::ParticleStore;
use crate::scenario::ImpactSetup;
use crate::solver::{DemConfig, DemSolver};
use crate::stress::{octahedral_shear, particle_stresses, Lever};
use crate::walls::WallShape;
use serde::Serialize;
use std::collections::HashMap;

/// How often (in steps) the state is checked for non-finite values.
pub(super) const FINITE_CHECK_INTERVAL: u64 = 1000;

/// One contact from first touch to separation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ContactEpisode {
    /// The particle (input index).
    pub particle: usize,
    /// The other particle, for a particle–particle contact.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub other_particle: Option<usize>,
    /// The wall, for a particle–wall contact.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wall: Option<usize>,
    /// Time of first touch (s), interpolated within the step from the approach speed.
    pub start_time: f64,
    /// Contact duration (s); up to the end of the run if still touching.
    pub duration: f64,
    /// Whether the bodies had separated before the run ended.
    pub ended: bool,
    /// Largest overlap (m).
    pub max_overlap: f64,
    /// Largest normal force (N).
    pub max_normal_force: f64,
}

/// Final state of one particle.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParticleOutcome {
    /// Final velocity (m/s).
    pub velocity: [f64; 3],
    /// Final angular velocity (rad/s).
    pub angular_velocity: [f64; 3],
    /// Peak octahedral shear stress over the run (Pa), from the average stress tensor
    /// with the forces on the undeformed surface ([`Lever::Surface`]).
    pub max_octahedral_shear: f64,
}

/// Everything an impact run produces (`summary.json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ImpactSummary {
    /// Time step used (s).
    pub time_step: f64,
    /// Steps taken.
    pub steps: u64,
    /// Contact episodes in order of first touch.
    pub contacts: Vec<ContactEpisode>,
    /// Particles in input order.
    pub particles: Vec<ParticleOutcome>,
    /// Walls in input order.
    pub walls: Vec<WallOutcome>,
    /// Kinetic energy at the start and at the end (J).
    pub kinetic_energy: [f64; 2],
    /// How often the time step had to be lowered below the rule's value because the
    /// contacts' stability limit was smaller (see `DemSolver::step`).
    pub time_step_reductions: u64,
}

/// The force the particles exerted on one wall.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WallOutcome {
    /// Total force at the end of the run (N).
    pub final_force: [f64; 3],
    /// Largest magnitude of the total force over the run (N).
    pub max_force: f64,
}

pub(super) struct Open {
    episode: usize,
    overlap: f64,
    separation_speed: f64,
    seen: bool,
}

/// Runs an impact setup with the `dem` solver.
///
/// Stops with [`SceneError::Unstable`] before the first step if the setup's speeds could
/// press a sphere in deeper than its radius ([`ImpactSetup::too_deep_impact`]),
/// and while running if the state becomes non-finite, if a fixed step passes the
/// contacts' stability limit, or if a particle ends the run wholly beyond a wall
/// ([`WallShape::is_wholly_beyond`]).
pub fn run_impact(setup: &ImpactSetup, config: DemConfig) -> Result<ImpactSummary, SceneError> {
    check_impacts_describable(setup)?;
    // Episodes are tracked by index across steps, so particles must keep their order.
    let mut dem = DemSolver::new(setup.materials.clone(), config.with_spatial_sort(false));
    for s in &setup.spheres {
        dem.add_particle(*s);
    }
    for w in &setup.walls {
        dem.add_wall(*w);
    }
    dem.prepare();
    let ke0 = dem.particles().kinetic_energy();
    let mut episodes: Vec<ContactEpisode> = Vec::new();
    let mut open: HashMap<(usize, Partner), Open> = HashMap::new();
    let mut stresses: Vec<Matrix> = Vec::new();
    let mut max_q = vec![0.0_f64; setup.spheres.len()];
    let mut max_wall_force = vec![0.0_f64; setup.walls.len()];
    while dem.time() < setup.duration {
        dem.step();
        dem.enforce_stability().map_err(SceneError::Unstable)?;
        for (m, w) in max_wall_force.iter_mut().zip(dem.walls()) {
            *m = m.max(w.force.norm());
        }
        if dem.steps() % FINITE_CHECK_INTERVAL == 0 {
            dem.check_finite().map_err(SceneError::Unstable)?;
        }
        let walls = dem.walls();
        track_contacts(
            (dem.time(), dem.dt()),
            dem.particles(),
            &dem,
            &|w| walls[w].velocity,
            &mut episodes,
            &mut open,
        );
        particle_stresses(dem.particles(), &dem, Lever::default(), &mut stresses);
        for (q, s) in max_q.iter_mut().zip(&stresses) {
            *q = q.max(octahedral_shear(s));
        }
    }
    dem.check_finite().map_err(SceneError::Unstable)?;
    check_contained(
        dem.particles(),
        dem.walls().iter().map(|w| w.shape),
        dem.time(),
    )?;
    close_open_episodes(&mut episodes, &open, dem.time());
    let p = dem.particles();
    Ok(ImpactSummary {
        time_step: dem.dt(),
        steps: dem.steps(),
        contacts: episodes,
        particles: outcomes(p, &max_q),
        walls: dem
            .walls()
            .iter()
            .zip(max_wall_force)
            .map(|(w, max_force)| WallOutcome {
                final_force: w.force.into(),
                max_force,
            })
            .collect(),
        kinetic_energy: [ke0, p.kinetic_energy()],
        time_step_reductions: dem.time_step_reductions(),
    })
}

/// Refuses a setup an impact of which no contact law here describes
/// ([`ImpactSetup::too_deep_impact`]): a library caller's setup has not been through
/// a scenario's validation.
pub(super) fn check_impacts_describable(setup: &ImpactSetup) -> Result<(), SceneError> {
    match setup.too_deep_impact() {
        Some((i, why)) => Err(SceneError::Unstable(format!("particles[{i}]: {why}"))),
        None => Ok(()),
    }
}

/// No particle ends wholly beyond a wall (`walls`: their shapes at the end time `t`,
/// s). Every wall is solid on its far side and a sphere there is pushed back out, but
/// an overlap past the sphere's diameter is far outside the small-overlap Hertz law
/// the impact is meant to measure, so the run's outcome would be silently wrong.
pub(super) fn check_contained(
    p: &ParticleStore,
    walls: impl Iterator<Item = WallShape>,
    t: f64,
) -> Result<(), SceneError> {
    for (w, shape) in walls.enumerate() {
        if let Some(i) = (0..p.len()).find(|&i| shape.is_wholly_beyond(&p.position[i], p.radius[i]))
        {
            return Err(SceneError::Unstable(format!(
                "particle {i} ends wholly beyond wall {w} at t = {t:.6e} s, an overlap \
                 deeper than its diameter: the impact speed is too high for the contact \
                 stiffness or the time step too large for the speed"
            )));
        }
    }
    Ok(())
}

/// Each particle's final velocities and its peak q over the run (`max_q`, Pa).
pub(super) fn outcomes(p: &ParticleStore, max_q: &[f64]) -> Vec<ParticleOutcome> {
    (0..p.len())
        .map(|i| ParticleOutcome {
            velocity: p.velocity[i].into(),
            angular_velocity: p.angular_velocity[i].into(),
            max_octahedral_shear: max_q[i],
        })
        .collect()
}

/// Gives the episodes still open at the end of the run (time `t`, s) their duration so
/// far.
pub(super) fn close_open_episodes(
    episodes: &mut [ContactEpisode],
    open: &HashMap<(usize, Partner), Open>,
    t: f64,
) {
    for o in open.values() {
        let e = &mut episodes[o.episode];
        e.duration = t - e.start_time;
    }
}

/// Opens, updates and closes contact episodes after a step. Touch and separation times
/// are placed inside the step by extrapolating the overlap linearly with the normal
/// relative speed, which is exact to O(dt²) because the Hertz force vanishes at δ = 0.
pub(super) fn track_contacts(
    (t, dt): (f64, f64),
    p: &ParticleStore,
    contacts: &dyn ContactSource,
    wall_velocity: &dyn Fn(usize) -> Vector,
    episodes: &mut Vec<ContactEpisode>,
    open: &mut HashMap<(usize, Partner), Open>,
) {
    for o in open.values_mut() {
        o.seen = false;
    }
    contacts.for_each_contact(&mut |c| {
        let partner_velocity = match c.partner {
            Partner::Particle(j) => p.velocity[j],
            Partner::Wall(w) => wall_velocity(w),
        };
        // Rotation adds nothing along n for spheres: ω × (l n) ⊥ n.
        let separation_speed = (partner_velocity - p.velocity[c.particle]).dot(&c.normal);
        let normal_force = -c.force.dot(&c.normal);
        let o = open.entry((c.particle, c.partner)).or_insert_with(|| {
            let start = if separation_speed < 0.0 {
                t - (c.overlap / -separation_speed).min(dt)
            } else {
                t - 0.5 * dt
            };
            episodes.push(ContactEpisode {
                particle: c.particle,
                other_particle: match c.partner {
                    Partner::Particle(j) => Some(j),
                    Partner::Wall(_) => None,
                },
                wall: match c.partner {
                    Partner::Wall(w) => Some(w),
                    Partner::Particle(_) => None,
                },
                start_time: start,
                duration: 0.0,
                ended: false,
                max_overlap: 0.0,
                max_normal_force: 0.0,
            });
            Open {
                episode: episodes.len() - 1,
                overlap: 0.0,
                separation_speed: 0.0,
                seen: true,
            }
        });
        o.seen = true;
        o.overlap = c.overlap;
        o.separation_speed = separation_speed;
        let e = &mut episodes[o.episode];
        e.max_overlap = e.max_overlap.max(c.overlap);
        e.max_normal_force = e.max_normal_force.max(normal_force);
    });
    open.retain(|_, o| {
        if o.seen {
            return true;
        }
        let e = &mut episodes[o.episode];
        let last = t - dt;
        let end = if o.separation_speed > 0.0 {
            last + (o.overlap / o.separation_speed).min(dt)
        } else {
            last + 0.5 * dt
        };
        e.duration = end - e.start_time;
        e.ended = true;
        false
    });
}
