//! [`CrushableGrains`]: the crushing layer and, in the `rapier-hertz` variant, the
//! Hertz–Mindlin contact forces, for the ball colliders of a rapier app.

use super::convert::{to_na, to_rapier};
use super::hooks::GrainContactFilter;
use super::index::GrainIndex;
use crate::breakage::{Breakage, BreakageConfig, BreakageEvent, Crushable, CrushingLayer};
use crate::contact_law::{local_damping, ContactLaw, ContactPair, Damping};
use crate::contacts::{ContactRecord, ContactSource, Partner};
use crate::material::{effective_mass, effective_radius, EffectiveModuli, Material, WallMaterial};
use crate::math::Vector;
use crate::particles::{ParticleStore, Sphere};
use crate::solver::timestep::{contact_stability_limit, density_scale_for, rayleigh_time};
use crate::solver::TimeStep;
use crate::strength::StrengthModel;
use crate::walls::Wall;
use rapier3d_f64::dynamics::{RigidBodyBuilder, RigidBodyHandle, RigidBodySet};
use rapier3d_f64::geometry::{Collider, ColliderBuilder, ColliderHandle};
use rapier3d_f64::math::Pose;
use rapier3d_f64::pipeline::{ActiveHooks, EventHandler, PhysicsHooks, PhysicsWorld};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Who resolves the grains' contacts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ContactMode {
    /// `rapier-hertz`: the project's Hertz–Mindlin law, applied as forces before each
    /// step; rapier integrates (symplectic Euler) but adds no contact response of its own.
    Hertz,
    /// `rapier-native`: rapier's constraint solver resolves the contacts and the layer only
    /// crushes. Limits: contacts are rigid with soft-constraint regularisation, not
    /// Hertzian, so overlaps, contact durations and restitution follow rapier's
    /// parameters rather than the material's stiffness; the grain stress uses the normal
    /// impulses the solver applied (friction impulses are left out); and at high
    /// confining stress the solver lets overlaps grow (see `docs/rapier.md`).
    Native,
}

/// Settings of [`CrushableGrains`], built with chained setters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GrainsConfig {
    /// Who resolves the contacts. Default: [`ContactMode::Hertz`].
    pub mode: ContactMode,
    /// Grain–grain and grain–body Coulomb friction μ. Default 0.5.
    pub friction: f64,
    /// Damping of the Hertz contacts (viscous, local or none). Default: none.
    pub damping: Damping,
    /// The time-step rule: a fraction of the smallest grain's Rayleigh time, or fixed.
    /// The world's `dt` is set from it whenever the grains change. Default: 0.2 T_R.
    pub time_step: TimeStep,
    /// Inertial-mass multiplier for every grain (density scaling, ≥ 1). Default 1.
    /// The weight stays the true m g: each grain body's gravity scale is 1 / multiplier.
    pub mass_scale: f64,
    /// Density scaling to this target step (s), per grain as in `DemConfig`
    /// (overrides `mass_scale`); as there, only the inertia is scaled, not the weight.
    /// Default: off.
    pub density_scaling: Option<f64>,
    /// The material of every non-grain collider the grains touch. Default: rigid.
    pub wall_material: WallMaterial,
    /// Hertz mode: fragments of one parent push each other apart with a force ramped
    /// from 0 to full over this time after their birth (s), the remedy for the pressure
    /// spike of the paper's overlapping fragments (see `DemConfig`). Default 0: instant.
    pub release_time: f64,
}

impl Default for GrainsConfig {
    fn default() -> Self {
        Self {
            mode: ContactMode::Hertz,
            friction: 0.5,
            damping: Damping::None,
            time_step: TimeStep::Safety(0.2),
            mass_scale: 1.0,
            density_scaling: None,
            wall_material: WallMaterial::Rigid,
            release_time: 0.0,
        }
    }
}

impl GrainsConfig {
    /// The grain settings a `DemConfig` describes: friction, damping, time-step rule and
    /// density scaling, in `mode`.
    pub fn from_dem(config: &crate::solver::DemConfig, mode: ContactMode) -> Self {
        Self {
            mode,
            friction: config.particle_friction,
            damping: config.damping,
            time_step: config.time_step,
            density_scaling: config.density_scaling,
            ..Self::default()
        }
    }

    /// Sets the contact mode.
    pub fn with_mode(mut self, mode: ContactMode) -> Self {
        self.mode = mode;
        self
    }

    /// Sets the friction coefficient.
    pub fn with_friction(mut self, friction: f64) -> Self {
        self.friction = friction;
        self
    }

    /// Sets the damping model of the Hertz contacts.
    pub fn with_damping(mut self, damping: Damping) -> Self {
        self.damping = damping;
        self
    }

    /// Sets the fragment release time (s).
    pub fn with_release_time(mut self, release_time: f64) -> Self {
        self.release_time = release_time;
        self
    }

    /// Sets the time-step safety factor (fraction of the Rayleigh time).
    pub fn with_safety(mut self, safety: f64) -> Self {
        self.time_step = TimeStep::Safety(safety);
        self
    }

    /// Sets the time-step rule.
    pub fn with_time_step(mut self, time_step: TimeStep) -> Self {
        self.time_step = time_step;
        self
    }

    /// Sets density scaling to the target step `target_dt` (s).
    pub fn with_density_scaling(mut self, target_dt: f64) -> Self {
        self.density_scaling = Some(target_dt);
        self
    }
}

/// History keys of analytic walls: (grain id, this + wall index); rapier colliders use
/// (grain id, u64::MAX − their number), far above.
const ANALYTIC_WALL_KEY: u64 = 1 << 62;

/// Where a contact's tangential displacement ξ is kept: its history key and the sign
/// that turns the stored ξ into the contact's own order.
#[derive(Clone, Copy)]
struct Spring {
    key: (u64, u64),
    sign: f64,
}

impl Spring {
    /// The spring between grains of ids `first` and `second`, in that order
    /// (`contact_law::mindlin::spring_key`).
    fn between(first: u64, second: u64) -> Self {
        let (key, sign) = crate::contact_law::mindlin::spring_key(first, second);
        Self { key, sign }
    }

    /// The spring between a grain and a wall (a wall never comes first).
    fn on_wall(grain: u64, wall_key: u64) -> Self {
        Self {
            key: (grain, wall_key),
            sign: 1.0,
        }
    }
}

/// A grain's rigid body and its ball collider.
pub type GrainHandles = (RigidBodyHandle, ColliderHandle);

/// One grain that broke during a step, with the handles of its fragments.
#[derive(Clone, Debug, PartialEq)]
pub struct GrainBreak {
    /// The broken grain's body and collider (both removed from the world).
    pub parent: GrainHandles,
    /// The fragments' bodies and colliders, now in the world.
    pub fragments: Vec<GrainHandles>,
    /// The log entry: time, stresses, strength, ids.
    pub event: BreakageEvent,
}

/// What happened during one [`CrushableGrains::step`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepReport {
    /// Whether a breakage pass ran.
    pub pass: bool,
    /// The grains that broke, if a breakage pass ran and found any.
    pub broken: Vec<GrainBreak>,
}

/// A reaction force the layer added to one of the app's own bodies, taken back after
/// the step so that the app's user forces are left as it set them.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
struct Reaction {
    body: RigidBodyHandle,
    force: Vector,
    torque: Vector,
}

/// The grains of a rapier world and everything the crushing layer needs about them:
/// their particle store (f64, mirrored from the bodies after every step), their contacts
/// of the last step, and the crushing layer.
///
/// The grains serialise (serde) beside the app's own snapshot of its `PhysicsWorld`
/// (rapier's `serde-serialize`, which this crate's `rapier` feature turns on): restored
/// together between two steps, they go on bit for bit, as the `rapier-hertz`
/// oedometer's checkpoint does ([`crate::scene::OedometerRapierRun`]). The buffers each
/// step refills are left out.
///
/// ```
/// use rapier3d_f64::prelude::*;
/// use rapier_crush::rapier::{CrushableGrains, GrainsConfig};
/// use rapier_crush::{BreakageConfig, Material, Sphere, StrengthModel, Vector};
///
/// let mut world = PhysicsWorld::new();
/// world.gravity = rapier3d_f64::math::Vector::new(0.0, 0.0, -9.81);
/// let ground = world.insert_body(RigidBodyBuilder::fixed());
/// world.insert_collider(ColliderBuilder::halfspace(nalgebra::Unit::new_unchecked(rapier3d_f64::math::Vector::Z)), Some(ground));
///
/// let quartz = Material::new(28e9, 0.25, 2650.0);
/// let mut grains = CrushableGrains::new(
///     vec![quartz],
///     GrainsConfig::default(),
///     Some((StrengthModel::weibull(3.3, 37.5e6, 2e-3), BreakageConfig::default())),
///     7,
/// );
/// let (_body, _collider) = grains.insert_grain(&mut world, Sphere::at_rest(Vector::new(0.0, 0.0, 1e-3), 1e-3, 0));
/// for _ in 0..100 {
///     let report = grains.step(&mut world, &(), &());
///     assert!(report.broken.is_empty()); // a grain resting on the ground does not break
/// }
/// assert!(grains.particles().position[0].z < 1e-3);
/// ```
#[derive(Serialize, Deserialize)]
pub struct CrushableGrains {
    config: GrainsConfig,
    materials: Vec<Material>,
    law: ContactLaw,
    state: GrainState,
    layer: Option<CrushingLayer>,
}

/// Everything but the crushing layer, so that the layer can borrow it as its solver.
/// Serialised with the grains, but for the buffers that each step refills.
#[derive(Serialize, Deserialize)]
struct GrainState {
    store: ParticleStore,
    bodies: Vec<RigidBodyHandle>,
    colliders: Vec<ColliderHandle>,
    index: GrainIndex,
    /// Analytic walls (planes, platens, inner cylinders), acting on grains in Hertz mode;
    /// they are `Partner::Wall(0..walls.len())`.
    walls: Vec<Wall>,
    /// Whether a step has run (walls can no longer be added).
    started: bool,
    /// Non-grain colliders the grains have touched, numbered as walls for the layer after
    /// the analytic walls.
    others: Vec<ColliderHandle>,
    other_index: HashMap<ColliderHandle, usize>,
    /// Materials of non-grain colliders that are not the default.
    wall_materials: HashMap<ColliderHandle, WallMaterial>,
    contacts: Vec<ContactRecord>,
    /// Tangential displacement by [`Spring`] key: (smaller id, larger id) between
    /// grains, (grain id, wall key) on walls; only with friction.
    history: HashMap<(u64, u64), Vector>,
    reactions: Vec<Reaction>,
    /// Force and torque of each grain, reused from step to step.
    #[serde(skip)]
    loads: (Vec<Vector>, Vec<Vector>),
    /// The previous step's history map, kept for its allocation.
    #[serde(skip)]
    spare_history: HashMap<(u64, u64), Vector>,
    time: f64,
    dt_dirty: bool,
    /// Handles of the breakages applied during the current step.
    #[serde(skip)]
    replaced: Vec<(GrainHandles, Vec<GrainHandles>)>,
    mode: ContactMode,
    friction: f64,
    mass_scale: f64,
    /// Target step of density scaling and the safety factor it assumes.
    density_scaling: Option<(f64, f64)>,
    /// E*, G* of material pairs, indexed `a * materials.len() + b`.
    pair_moduli: Vec<EffectiveModuli>,
    /// Restitution handed to rapier's solver in Native mode: 1 without damping, e for
    /// viscous damping, 0 for local damping.
    restitution: f64,
    materials: Vec<Material>,
}

impl CrushableGrains {
    /// A layer over `materials`, with strengths and breakage passes if `crushing` is
    /// given (without it, nothing can break and no stress is ever computed), and the
    /// strength stream seeded by `seed`.
    pub fn new(
        materials: Vec<Material>,
        config: GrainsConfig,
        crushing: Option<(StrengthModel, BreakageConfig)>,
        seed: u64,
    ) -> Self {
        Self {
            law: ContactLaw::new(&config.damping),
            layer: crushing.map(|(s, b)| CrushingLayer::new(s, b, seed)),
            state: GrainState {
                store: ParticleStore::new(),
                bodies: Vec::new(),
                colliders: Vec::new(),
                index: GrainIndex::default(),
                walls: Vec::new(),
                started: false,
                others: Vec::new(),
                other_index: HashMap::new(),
                wall_materials: HashMap::new(),
                contacts: Vec::new(),
                history: HashMap::new(),
                reactions: Vec::new(),
                loads: (Vec::new(), Vec::new()),
                spare_history: HashMap::new(),
                time: 0.0,
                dt_dirty: true,
                replaced: Vec::new(),
                mode: config.mode,
                friction: config.friction,
                mass_scale: config.mass_scale,
                density_scaling: config.density_scaling.map(|t| {
                    let safety = match config.time_step {
                        TimeStep::Safety(s) => s,
                        TimeStep::Fixed(_) => 0.2,
                    };
                    (t, safety)
                }),
                restitution: match config.damping {
                    Damping::None => 1.0,
                    Damping::Viscous { restitution } => restitution,
                    Damping::Local { .. } => 0.0,
                },
                pair_moduli: (0..materials.len() * materials.len())
                    .map(|k| {
                        let n = materials.len();
                        EffectiveModuli::between(&materials[k / n], &materials[k % n])
                    })
                    .collect(),
                materials: materials.clone(),
            },
            materials,
            config,
        }
    }

    /// Creates a grain: a dynamic body with one ball collider for `sphere` (position,
    /// velocity, spin, radius, material index). It never sleeps and has no CCD (grains
    /// move far less than their size per step).
    pub fn insert_grain(&mut self, world: &mut PhysicsWorld, sphere: Sphere) -> GrainHandles {
        let i = self.state.store.push(sphere, &self.materials);
        let handles = self.state.spawn(world, i);
        if let Some(layer) = &mut self.layer {
            layer.register(&self.state.store);
        }
        handles
    }

    /// The grains as a particle store (positions, velocities, radii, masses, ids), as of
    /// the end of the last step.
    pub fn particles(&self) -> &ParticleStore {
        &self.state.store
    }

    /// The body and collider of grain `i` of [`Self::particles`].
    pub fn handles(&self, i: usize) -> GrainHandles {
        (self.state.bodies[i], self.state.colliders[i])
    }

    /// The grain index of a collider, if it is a grain.
    pub fn grain_of(&self, collider: ColliderHandle) -> Option<usize> {
        self.state.index.get(collider)
    }

    /// The contacts of the last step (grain–grain, and grain–other collider as
    /// [`Partner::Wall`] numbered in order of first contact, see [`Self::other_collider`]).
    /// After a step in which grains broke, the records still index the particle store as
    /// it was before the replacement, until the next step.
    pub fn contacts(&self) -> &[ContactRecord] {
        &self.state.contacts
    }

    /// The contacts of the last step as a [`ContactSource`], for the stress functions
    /// (`crate::stress::particle_stresses`) and contact statistics.
    pub fn contact_source(&self) -> &dyn ContactSource {
        &self.state.contacts
    }

    /// The collider behind [`Partner::Wall`]`(k)`, if `k` is not an analytic wall.
    pub fn other_collider(&self, k: usize) -> Option<ColliderHandle> {
        let j = k.checked_sub(self.state.walls.len())?;
        self.state.others.get(j).copied()
    }

    /// Adds an analytic wall — a plane, a circular platen (a solid piston) or the inner
    /// surface of a cylinder, with exact distances — that acts on the grains in Hertz
    /// mode with its own material, friction and prescribed velocity, for containers that
    /// rapier has no shape for (parry has no inner cylinder). Its index `k` is
    /// [`Partner::Wall`]`(k)`. Walls must be added before the first step.
    pub fn add_wall(&mut self, wall: Wall) -> Result<usize, &'static str> {
        if self.state.started {
            return Err("analytic walls must be added before the first step");
        }
        if self.config.mode != ContactMode::Hertz {
            return Err("analytic walls act only in ContactMode::Hertz");
        }
        self.state.walls.push(wall);
        Ok(self.state.walls.len() - 1)
    }

    /// The analytic walls, with the force the grains exerted on each in the last step (N).
    pub fn walls(&self) -> &[Wall] {
        &self.state.walls
    }

    /// Mutable access to the analytic walls (to set their velocity).
    pub fn walls_mut(&mut self) -> &mut [Wall] {
        &mut self.state.walls
    }

    /// The crushing layer (strengths, breakage log), if the grains can break.
    pub fn layer(&self) -> Option<&CrushingLayer> {
        self.layer.as_ref()
    }

    /// Simulated time (s) as counted by the layer.
    pub fn time(&self) -> f64 {
        self.state.time
    }

    /// The time step the grains are run at (s): `safety` × the smallest Rayleigh time,
    /// or the fixed step.
    pub fn time_step(&self) -> f64 {
        let safety = match self.config.time_step {
            TimeStep::Fixed(dt) => return dt,
            TimeStep::Safety(s) => s,
        };
        let p = &self.state.store;
        (0..p.len())
            .map(|i| {
                safety * rayleigh_time(p.radius[i], &self.materials[p.material[i]], p.mass_scale[i])
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// The stability limit of the grains' contacts of the last step (s), as
    /// [`DemSolver::stability_limit`](crate::DemSolver::stability_limit): 2/ω_max with
    /// ω_max² ≤ max_i 2 Σ_j k_ij / m_i over the Hertz tangent stiffnesses. Meaningful in
    /// Hertz mode (rapier-native's contacts are constraints, not springs).
    pub fn stability_limit(&self) -> f64 {
        let p = &self.state.store;
        let mut k_sum = vec![0.0_f64; p.len()];
        for c in &self.state.contacts {
            // The tangent stiffness of a Hertz contact is 3/2 of its secant F_n/δ.
            let f_n = -c.force.dot(&c.normal);
            if c.overlap <= 0.0 || f_n <= 0.0 {
                continue;
            }
            let k = 1.5 * f_n / c.overlap;
            k_sum[c.particle] += k;
            if let Partner::Particle(j) = c.partner {
                k_sum[j] += k;
            }
        }
        contact_stability_limit(k_sum, p)
    }

    /// Keeps the world's step below [`Self::stability_limit`] in Hertz mode: a fixed
    /// step past it is an error naming both; a safety-factor step is lowered to half the
    /// limit (until the grains next change) and returned.
    pub fn enforce_stability(&mut self, world: &mut PhysicsWorld) -> Result<Option<f64>, String> {
        if self.config.mode != ContactMode::Hertz {
            return Ok(None);
        }
        let (dt, limit) = (world.integration_parameters.dt, self.stability_limit());
        if dt <= limit {
            return Ok(None);
        }
        match self.config.time_step {
            TimeStep::Fixed(_) => Err(format!(
                "the fixed time step {dt:.3e} s exceeds the stability limit {limit:.3e} s of the grains' contacts (2/ω_max of their Hertz stiffness) at t = {:.6e} s",
                self.state.time
            )),
            TimeStep::Safety(_) => {
                world.integration_parameters.dt = 0.5 * limit;
                Ok(Some(0.5 * limit))
            }
        }
    }

    /// Gives a non-grain collider an elastic material (the default is
    /// [`GrainsConfig::wall_material`]). The friction of grain contacts with it is the
    /// collider's own friction coefficient.
    pub fn set_collider_material(&mut self, collider: ColliderHandle, material: WallMaterial) {
        self.state.wall_materials.insert(collider, material);
    }

    /// Advances the world by one step: in Hertz mode, first applies the contact forces
    /// of the current poses (and sets the world's `dt` when the grains changed), then
    /// steps the world with the grain filter in front of the app's `hooks`; in Native
    /// mode it steps the world and reads the solver's impulses. Then mirrors the grains
    /// and, on the breakage interval, replaces the grains that fail.
    pub fn step(
        &mut self,
        world: &mut PhysicsWorld,
        hooks: &dyn PhysicsHooks,
        events: &dyn EventHandler,
    ) -> StepReport {
        if self.state.dt_dirty {
            if !self.state.store.is_empty() {
                configure_world(world, self.time_step(), &self.state.store, self.config.mode);
            }
            self.state.dt_dirty = false;
        }
        let dt = world.integration_parameters.dt;
        self.state.started = true;
        match self.config.mode {
            ContactMode::Hertz => {
                self.state
                    .hertz_contacts(world, &self.config, &self.law, dt);
                self.state
                    .apply_loads(world, self.config.damping.local_alpha());
                let filter = GrainContactFilter {
                    grains: &self.state.index,
                    inner: hooks,
                };
                world.step_with_events(&filter, events);
                self.state.take_back_reactions(&mut world.bodies);
                self.state.move_walls(dt);
            }
            ContactMode::Native => {
                world.step_with_events(hooks, events);
                self.state.native_contacts(world, dt);
            }
        }
        self.state.time += dt;
        self.state.mirror(&world.bodies);
        self.breakage_pass(world)
    }

    fn breakage_pass(&mut self, world: &mut PhysicsWorld) -> StepReport {
        let Some(layer) = &mut self.layer else {
            return StepReport::default();
        };
        let before = layer.events().len();
        let broke = layer.step(&mut InWorld {
            state: &mut self.state,
            world,
        });
        if !matches!(broke, Some(1..)) {
            return StepReport {
                pass: broke.is_some(),
                broken: Vec::new(),
            };
        }
        self.state.dt_dirty = true;
        let replaced = std::mem::take(&mut self.state.replaced);
        let broken = layer.events()[before..]
            .iter()
            .zip(replaced)
            .map(|(event, (parent, fragments))| GrainBreak {
                parent,
                fragments,
                event: event.clone(),
            })
            .collect();
        StepReport { pass: true, broken }
    }
}

/// Sets the integration parameters a grain simulation needs: the step, and a length unit
/// of one smallest radius, because every `normalized_*` parameter is scaled by it and the
/// defaults (made for metre-sized game objects) give millimetre grains a prediction
/// distance of several diameters (measured: rapier-native did not finish one step of
/// 2,000 grains of r = 0.5 mm in 60 s with the default length unit of 1 m). In Hertz
/// mode the prediction distance is the DEM skin (0.1 r_min), speeds are not capped and
/// one solver iteration suffices, since rapier solves no grain contact.
fn configure_world(world: &mut PhysicsWorld, dt: f64, store: &ParticleStore, mode: ContactMode) {
    let r_min = store.radius.iter().copied().fold(f64::INFINITY, f64::min);
    let p = &mut world.integration_parameters;
    p.dt = dt;
    p.length_unit = r_min;
    if mode == ContactMode::Hertz {
        p.normalized_prediction_distance = 0.1;
        p.normalized_max_linear_velocity = f64::MAX;
        p.num_solver_iterations = 1;
    }
}

impl GrainState {
    /// Creates the body and collider of store entry `i`.
    fn spawn(&mut self, world: &mut PhysicsWorld, i: usize) -> GrainHandles {
        let p = &self.store;
        let material = &self.materials[p.material[i]];
        let scale = self
            .density_scaling
            .map_or(self.mass_scale, |(target, safety)| {
                density_scale_for(target, safety, p.radius[i], material)
            });
        let body = RigidBodyBuilder::dynamic()
            .translation(to_rapier(&p.position[i]))
            .linvel(to_rapier(&p.velocity[i]))
            .angvel(to_rapier(&p.angular_velocity[i]))
            .can_sleep(false)
            .ccd_enabled(false)
            // Rapier weighs a body's (here scaled) mass; density scaling, as in `dem`,
            // scales the inertia only, so the weight is brought back to the true m g.
            .gravity_scale(1.0 / scale);
        let mut collider = ColliderBuilder::ball(p.radius[i])
            .density(material.density * scale)
            .friction(self.friction)
            .restitution(self.restitution);
        if self.mode == ContactMode::Hertz {
            collider = collider.active_hooks(ActiveHooks::FILTER_CONTACT_PAIRS);
        }
        let (b, c) = world.insert(body, collider);
        self.store.mass_scale[i] = scale;
        // Grains are spawned in store order, always as the next entry.
        debug_assert_eq!(i, self.bodies.len());
        self.bodies.push(b);
        self.colliders.push(c);
        self.index.insert(c, i);
        self.dt_dirty = true;
        (b, c)
    }

    /// Copies the grains' poses and velocities from their bodies.
    fn mirror(&mut self, bodies: &RigidBodySet) {
        for (i, &h) in self.bodies.iter().enumerate() {
            if let Some(rb) = bodies.get(h) {
                self.store.position[i] = to_na(rb.translation());
                self.store.velocity[i] = to_na(rb.linvel());
                self.store.angular_velocity[i] = to_na(rb.angvel());
            }
        }
    }

    /// The wall number of a non-grain collider, assigning one on first contact.
    fn other(&mut self, c: ColliderHandle) -> usize {
        let first = self.walls.len();
        *self.other_index.entry(c).or_insert_with(|| {
            self.others.push(c);
            first + self.others.len() - 1
        })
    }

    /// The Hertz–Mindlin contacts of every grain with every analytic wall; the walls'
    /// reaction forces are summed into their `force`.
    fn wall_contacts(&mut self, law: &ContactLaw, dt: f64, live: &mut HashMap<(u64, u64), Vector>) {
        let (p, history, contacts) = (&self.store, &self.history, &mut self.contacts);
        for (w, wall) in self.walls.iter_mut().enumerate() {
            wall.force = Vector::zeros();
            for i in 0..p.len() {
                let Some(t) = wall.shape.touch(&p.position[i], p.radius[i]) else {
                    continue;
                };
                if t.overlap <= 0.0 {
                    continue;
                }
                let n = t.normal;
                let li = p.radius[i] - 0.5 * t.overlap;
                let v_rel = wall.velocity - (p.velocity[i] + p.angular_velocity[i].cross(&n) * li);
                let em = EffectiveModuli::with_wall(&self.materials[p.material[i]], &wall.material);
                let pair = ContactPair {
                    e_eff: em.young,
                    g_eff: em.shear,
                    r_eff: p.radius[i],
                    m_eff: p.inertial_mass(i),
                    friction: wall.friction,
                };
                let spring = Spring::on_wall(p.id[i], ANALYTIC_WALL_KEY + w as u64);
                let force = evaluate(
                    law,
                    &pair,
                    (t.overlap, &n, &v_rel),
                    history,
                    spring,
                    dt,
                    live,
                );
                wall.force -= force;
                contacts.push(ContactRecord {
                    particle: i,
                    partner: Partner::Wall(w),
                    point: p.position[i] + n * li,
                    normal: n,
                    overlap: t.overlap,
                    force,
                });
            }
        }
    }

    /// Moves the analytic walls by their velocity over `dt`.
    fn move_walls(&mut self, dt: f64) {
        for wall in &mut self.walls {
            let dx = wall.velocity * dt;
            wall.shape.translate(&dx);
        }
    }

    /// Evaluates the Hertz–Mindlin force of every candidate pair of the narrow phase that
    /// involves a grain, from the current poses.
    fn hertz_contacts(
        &mut self,
        world: &PhysicsWorld,
        config: &GrainsConfig,
        law: &ContactLaw,
        dt: f64,
    ) {
        self.contacts.clear();
        let mut live = std::mem::take(&mut self.spare_history);
        live.clear();
        for pair in world.narrow_phase.contact_pairs() {
            let (a, b) = (pair.collider1, pair.collider2);
            let record = match (self.index.get(a), self.index.get(b)) {
                (Some(i), Some(j)) => {
                    self.grain_pair(i.min(j), i.max(j), config, law, dt, &mut live)
                }
                (Some(i), None) => self.grain_other(world, i, b, config, law, dt, &mut live),
                (None, Some(j)) => self.grain_other(world, j, a, config, law, dt, &mut live),
                (None, None) => None,
            };
            if let Some(r) = record {
                self.contacts.push(r);
            }
        }
        self.wall_contacts(law, dt, &mut live);
        // History lives exactly as long as the contact.
        self.spare_history = std::mem::replace(&mut self.history, live);
    }

    fn grain_pair(
        &self,
        i: usize,
        j: usize,
        config: &GrainsConfig,
        law: &ContactLaw,
        dt: f64,
        live: &mut HashMap<(u64, u64), Vector>,
    ) -> Option<ContactRecord> {
        let p = &self.store;
        let d = p.position[j] - p.position[i];
        let dist = d.norm();
        let (ri, rj) = (p.radius[i], p.radius[j]);
        let overlap = ri + rj - dist;
        if overlap <= 0.0 || dist <= 0.0 {
            return None;
        }
        let n = d / dist;
        let (li, lj) = (ri - 0.5 * overlap, rj - 0.5 * overlap);
        let v_rel = (p.velocity[j] - p.angular_velocity[j].cross(&n) * lj)
            - (p.velocity[i] + p.angular_velocity[i].cross(&n) * li);
        let em = self.pair_moduli[p.material[i] * self.materials.len() + p.material[j]];
        let pair = ContactPair {
            e_eff: em.young,
            g_eff: em.shear,
            r_eff: effective_radius(ri, rj),
            m_eff: effective_mass(p.inertial_mass(i), p.inertial_mass(j)),
            friction: config.friction,
        };
        let force = evaluate(
            law,
            &pair,
            (overlap, &n, &v_rel),
            &self.history,
            Spring::between(p.id[i], p.id[j]),
            dt,
            live,
        );
        let scale = if p.are_siblings(i, j) && config.release_time > 0.0 {
            ((self.time - p.birth[i]) / config.release_time).clamp(0.0, 1.0)
        } else {
            1.0
        };
        Some(ContactRecord {
            particle: i,
            partner: Partner::Particle(j),
            point: p.position[i] + n * li,
            normal: n,
            overlap,
            force: force * scale,
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn grain_other(
        &mut self,
        world: &PhysicsWorld,
        i: usize,
        other: ColliderHandle,
        config: &GrainsConfig,
        law: &ContactLaw,
        dt: f64,
        live: &mut HashMap<(u64, u64), Vector>,
    ) -> Option<ContactRecord> {
        let co = world.colliders.get(other)?;
        let centre = self.store.position[i];
        let ri = self.store.radius[i];
        // The exact geometry of a sphere against any shape: the nearest point of the
        // shape's boundary to the centre. (parry 0.31's `query::contact` of a ball of
        // r = 10 mm, 0.1 mm into a half-space, returned dist = −19.9 mm here.)
        let proj = co
            .shape()
            .project_point(&collider_pose(world, co), to_rapier(&centre), false);
        let to_surface = to_na(proj.point) - centre;
        let d = to_surface.norm();
        if d <= 0.0 {
            return None;
        }
        let (n, overlap) = if proj.is_inside {
            (-to_surface / d, ri + d)
        } else {
            (to_surface / d, ri - d)
        };
        if overlap <= 0.0 {
            return None;
        }
        let k = self.other(other);
        let p = &self.store;
        let li = ri - 0.5 * overlap;
        let point = centre + n * li;
        let v_other = co
            .parent()
            .and_then(|h| world.bodies.get(h))
            .map_or(Vector::zeros(), |rb| {
                to_na(rb.velocity_at_point(to_rapier(&point)))
            });
        let v_rel = v_other - (p.velocity[i] + p.angular_velocity[i].cross(&n) * li);
        let wall = self
            .wall_materials
            .get(&other)
            .unwrap_or(&config.wall_material);
        let em = EffectiveModuli::with_wall(&self.materials[p.material[i]], wall);
        let pair = ContactPair {
            e_eff: em.young,
            g_eff: em.shear,
            r_eff: ri,
            m_eff: p.inertial_mass(i),
            friction: co.friction(),
        };
        let force = evaluate(
            law,
            &pair,
            (overlap, &n, &v_rel),
            &self.history,
            Spring::on_wall(p.id[i], u64::MAX - k as u64),
            dt,
            live,
        );
        Some(ContactRecord {
            particle: i,
            partner: Partner::Wall(k),
            point,
            normal: n,
            overlap,
            force,
        })
    }

    /// Sets each grain's force and torque to its contact loads (with PFC local damping
    /// `alpha`), and adds the reactions to the app's dynamic bodies.
    fn apply_loads(&mut self, world: &mut PhysicsWorld, alpha: f64) {
        let n = self.store.len();
        let (mut force, mut torque) = std::mem::take(&mut self.loads);
        force.clear();
        force.resize(n, Vector::zeros());
        torque.clear();
        torque.resize(n, Vector::zeros());
        self.reactions.clear();
        for c in &self.contacts {
            let i = c.particle;
            let normal_part = c.normal * c.force.dot(&c.normal);
            let tangential = c.force - normal_part;
            let lever_i = c.point - self.store.position[i];
            force[i] += c.force;
            torque[i] += lever_i.cross(&tangential);
            match c.partner {
                Partner::Particle(j) => {
                    let lever_j = c.point - self.store.position[j];
                    force[j] -= c.force;
                    torque[j] -= lever_j.cross(&tangential);
                }
                Partner::Wall(k) => {
                    // Analytic walls move as prescribed; only colliders' bodies react.
                    let collider = k.checked_sub(self.walls.len()).map(|j| self.others[j]);
                    let Some(body) = collider
                        .and_then(|c| world.colliders.get(c))
                        .and_then(|co| co.parent())
                    else {
                        continue;
                    };
                    if let Some(rb) = world.bodies.get(body).filter(|rb| rb.is_dynamic()) {
                        let lever = c.point - to_na(rb.center_of_mass());
                        self.reactions.push(Reaction {
                            body,
                            force: -c.force,
                            torque: -lever.cross(&c.force),
                        });
                    }
                }
            }
        }
        let gravity = to_na(world.gravity);
        for (i, &h) in self.bodies.iter().enumerate() {
            let Some(rb) = world.bodies.get_mut(h) else {
                continue;
            };
            let v = &self.store.velocity[i];
            let w = &self.store.angular_velocity[i];
            let (f, t) = if alpha > 0.0 {
                // PFC damps the whole unbalanced force, weight included, as `dem` does.
                // Rapier adds the weight itself, so it is damped here and taken out again;
                // damping the contact force alone would hold a grain resting on a floor
                // anywhere its contact force is within α of its weight.
                let weight = gravity * (rb.mass() * rb.gravity_scale());
                (
                    local_damping(force[i] + weight, v, alpha) - weight,
                    local_damping(torque[i], w, alpha),
                )
            } else {
                (force[i], torque[i])
            };
            rb.reset_forces(false);
            rb.reset_torques(false);
            rb.add_force(to_rapier(&f), false);
            rb.add_torque(to_rapier(&t), false);
        }
        for r in &self.reactions {
            if let Some(rb) = world.bodies.get_mut(r.body) {
                rb.add_force(to_rapier(&r.force), true);
                rb.add_torque(to_rapier(&r.torque), true);
            }
        }
        self.loads = (force, torque);
    }

    /// Removes the reactions added before the step from the app's bodies.
    fn take_back_reactions(&mut self, bodies: &mut RigidBodySet) {
        for r in &self.reactions {
            if let Some(rb) = bodies.get_mut(r.body) {
                rb.add_force(to_rapier(&-r.force), false);
                rb.add_torque(to_rapier(&-r.torque), false);
            }
        }
    }

    /// Reads the grain contacts from rapier's solver: the normal impulse each contact
    /// point applied during the step, divided by `dt`, at the manifold's world normal.
    fn native_contacts(&mut self, world: &PhysicsWorld, dt: f64) {
        self.contacts.clear();
        for pair in world.narrow_phase.contact_pairs() {
            let (a, b) = (pair.collider1, pair.collider2);
            let (ia, ib) = (self.index.get(a), self.index.get(b));
            if ia.is_none() && ib.is_none() {
                continue;
            }
            let rapier3d_f64::geometry::PairContacts::Rigid(rigid) = &pair.contacts else {
                continue;
            };
            let Some(co1) = world.colliders.get(a) else {
                continue;
            };
            for m in rigid.solver_manifolds() {
                let n = to_na(m.data.normal);
                let impulse: f64 = m.points.iter().map(|pt| pt.data.impulse).sum();
                let depth = m.points.iter().map(|pt| -pt.dist).fold(0.0, f64::max);
                if impulse <= 0.0 || m.points.is_empty() {
                    continue;
                }
                let mut point = Vector::zeros();
                for pt in &m.points {
                    point += to_na(co1.position().transform_point(pt.local_p1));
                }
                point /= m.points.len() as f64;
                // Force on collider 1 pushes it away from collider 2.
                let f1 = -n * (impulse / dt);
                // Seen from the grain: from collider 1's side, or flipped to collider 2's.
                let (particle, partner, side) = match (ia, ib) {
                    (Some(i), Some(j)) if i < j => (i, Partner::Particle(j), 1.0),
                    (Some(i), Some(j)) => (j, Partner::Particle(i), -1.0),
                    (Some(i), None) => (i, Partner::Wall(self.other(b)), 1.0),
                    (None, Some(j)) => (j, Partner::Wall(self.other(a)), -1.0),
                    (None, None) => continue,
                };
                self.contacts.push(ContactRecord {
                    particle,
                    partner,
                    point,
                    normal: n * side,
                    overlap: depth,
                    force: f1 * side,
                });
            }
        }
    }
}

/// The contact law's force on the grain (N) for `pair` at (overlap, normal, relative
/// velocity), with the tangential history of `spring` read from `history` and carried
/// into `live` for the next step when the contact has friction (none is kept otherwise).
fn evaluate(
    law: &ContactLaw,
    pair: &ContactPair,
    (overlap, n, v_rel): (f64, &Vector, &Vector),
    history: &HashMap<(u64, u64), Vector>,
    spring: Spring,
    dt: f64,
    live: &mut HashMap<(u64, u64), Vector>,
) -> Vector {
    if pair.friction <= 0.0 {
        return law.evaluate(pair, overlap, n, v_rel, None, dt).total;
    }
    let stored = history
        .get(&spring.key)
        .copied()
        .unwrap_or_else(Vector::zeros);
    let mut xi = stored * spring.sign;
    let f = law.evaluate(pair, overlap, n, v_rel, Some(&mut xi), dt);
    live.insert(spring.key, xi * spring.sign);
    f.total
}

/// A collider's current world pose, from its parent body: a collider's own `position()`
/// is synchronised only inside `step()`, so after an app moves a body it is stale
/// (measured: after `set_translation` from z = 0.5 to 0.7 m the collider still reported
/// 0.5 m).
fn collider_pose(world: &PhysicsWorld, co: &Collider) -> Pose {
    match co.parent().and_then(|h| world.bodies.get(h)) {
        Some(rb) => *rb.position() * co.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY),
        None => *co.position(),
    }
}

/// The grains together with the world their fragments go into: what the crushing
/// layer works on.
struct InWorld<'a> {
    state: &'a mut GrainState,
    world: &'a mut PhysicsWorld,
}

impl ContactSource for InWorld<'_> {
    fn for_each_contact(&self, f: &mut dyn FnMut(&ContactRecord)) {
        self.state.contacts.for_each_contact(f);
    }
}

impl Crushable for InWorld<'_> {
    fn particle_store(&self) -> &ParticleStore {
        &self.state.store
    }

    fn sim_time(&self) -> f64 {
        self.state.time
    }

    fn gravity(&self) -> Vector {
        to_na(self.world.gravity)
    }

    fn apply_breakages(&mut self, breakages: &[Breakage]) -> Vec<Vec<u64>> {
        self.state.replace(self.world, breakages)
    }
}

impl GrainState {
    /// Removes each broken grain's body and collider and creates its fragments'.
    fn replace(&mut self, world: &mut PhysicsWorld, breakages: &[Breakage]) -> Vec<Vec<u64>> {
        let parents: Vec<GrainHandles> = breakages
            .iter()
            .map(|b| (self.bodies[b.index], self.colliders[b.index]))
            .collect();
        for &(body, collider) in &parents {
            self.index.remove(collider);
            world.remove_body(body);
        }
        let mut doomed: Vec<usize> = breakages.iter().map(|b| b.index).collect();
        doomed.sort_unstable_by(|a, b| b.cmp(a));
        doomed.dedup();
        for &i in &doomed {
            self.bodies.swap_remove(i);
            self.colliders.swap_remove(i);
        }
        for (k, &c) in self.colliders.iter().enumerate() {
            self.index.insert(c, k);
        }
        let first = self.store.len() - doomed.len();
        let ids = self.store.apply_breakages(breakages, self.time);
        let mut next = first;
        self.replaced.clear();
        for (parent, new) in parents.into_iter().zip(&ids) {
            let fragments = (0..new.len())
                .map(|_| {
                    let handles = self.spawn(world, next);
                    next += 1;
                    handles
                })
                .collect();
            self.replaced.push((parent, fragments));
        }
        ids
    }
}
