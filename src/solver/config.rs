//! Settings of the explicit DEM solver.

use super::timestep::TimeStep;
use crate::contact_law::Damping;
use crate::math::Vector;
use serde::{Deserialize, Serialize};

/// Configuration of a [`DemSolver`](super::DemSolver), built with chained setters.
///
/// ```
/// use rapier_crush::{DemConfig, Damping, TimeStep, Vector};
/// let config = DemConfig::default()
///     .with_gravity(Vector::new(0.0, 0.0, -9.81))
///     .with_damping(Damping::Viscous { restitution: 0.5 })
///     .with_friction(0.5)
///     .with_time_step(TimeStep::Safety(0.2));
/// assert_eq!(config.particle_friction, 0.5);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemConfig {
    /// Gravitational acceleration (m/s²). Default: none.
    pub gravity: Vector,
    /// Damping model. Default: none.
    pub damping: Damping,
    /// Particle–particle Coulomb friction μ. Default: 0 (then no tangential history).
    pub particle_friction: f64,
    /// Time-step rule. Default: 0.2 × the smallest Rayleigh time.
    pub time_step: TimeStep,
    /// Density scaling to this target time step (s), PFC-style; `None` (default) is off.
    /// Each particle's inertia is scaled so that safety × its Rayleigh time reaches the
    /// target; and where its contacts alone would still put the stability limit below
    /// the step (a tiny fragment pressed deep into a grain or a wall, k ∝ √δ), its inertia
    /// is raised further instead of the whole system's step being lowered. Only the
    /// inertial mass is scaled, so gravity and mass balance stay physical.
    pub density_scaling: Option<f64>,
    /// Verlet skin of each particle as a fraction of min(r, 2 r_min), or with a
    /// [`Self::skin_floor`] of its radius clamped to [floor × r̄, r̄]. Default 0.1.
    pub skin_fraction: f64,
    /// Steps a moving particle's skin should last at its speed when the lists are
    /// built: s_i = max(base, |v_i| dt × `skin_steps`), at most ten times the base skin.
    /// Fast particles (fresh fragments) then no longer force a rebuild of the whole list
    /// every few steps, while the slow majority keeps the thin base skin. 0 turns it
    /// off. Default 50.
    #[serde(default = "default_skin_steps")]
    pub skin_steps: f64,
    /// Floor of the base skins as a fraction of the mean radius r̄ at each list build;
    /// 0 (default) ties them to the smallest particle instead. With a floor, a
    /// particle's base skin is `skin_fraction` × its radius clamped to [floor × r̄, r̄],
    /// so that sub-micron fines stop forcing a rebuild every few steps: 0.25 made the
    /// 30 MPa level of the scaled silica run 2.63× faster (`docs/benchmarks.md`). Only
    /// the pair lists change, not a contact, but rebuilds reorder the particles, so runs
    /// with and without it differ by round-off and then chaotically.
    #[serde(default)]
    pub skin_floor: f64,
    /// Largest skin of a particle as a multiple of its own radius, applied after the
    /// floor and the speed term; 0 (default) sets no cap. The floor gives a 1 µm fine
    /// the skin of a 100 µm one, and a crowd of such fines (the debris of a cascade in
    /// one contact) then lists every pair within it: 1,181 fines under 10 µm took a
    /// list from 16,848 to 481,134 pairs on 6,608 particles and stalled a level. With a
    /// cap c, a fine's skin reaches at most c times its own radius beyond its surface,
    /// so it lists only its real neighbourhood. The price is rebuilds: a capped fine
    /// uses up its thin skin within a few steps, and where fines are scattered rather
    /// than crowded c = 1 rebuilt 3.6 times as often as no cap and stalled a level
    /// (`docs/benchmarks.md`); [`Self::skin_cap_crowd`] keeps the cap to crowds. Only
    /// the lists change, never a contact, but rebuilds at other moments reorder the
    /// particles, so runs with and without it part by round-off.
    #[serde(default)]
    pub skin_cap: f64,
    /// Crowd above which [`Self::skin_cap`] applies. The fines are the particles whose
    /// skin exceeds the cap; at each list build they are binned in cubes of side twice
    /// the thinnest fine skin, and only a fine with more than this many fines in its
    /// cube and the 26 around it is capped (`neighbor::SkinCap`). Scattered fines then
    /// keep the floor's skin and its rare rebuilds, while a crowd lists only its real
    /// neighbours. 0 (default) caps every fine.
    #[serde(default)]
    pub skin_cap_crowd: usize,
    /// Most particles that may be relisted on their own when they have used their skins:
    /// if no more have (and no wall has moved past its skin), only their pairs are found
    /// again, each from where it is now, and every other pair is kept
    /// (`neighbor::PairList::relist`); otherwise, or with 0, every list is built again.
    /// In a cascade one fragment in flight otherwise forces a build of every list every
    /// few steps. Only the lists change, never a contact, but relisting instead of a
    /// build leaves the particles' order as it was, so runs with and without it part by
    /// round-off. Default 0.
    #[serde(default)]
    pub relist_limit: usize,
    /// Fragment release time (s): the force between two fragments of the same parent
    /// ramps from 0 to its full value over this time after the breakage, which spreads
    /// out the pressure spike of their initial overlap. 0 (default) releases at once, as
    /// in the paper.
    pub fragment_release_time: f64,
    /// Energy-capped release: sibling fragments act elastically with only part of their
    /// initial overlap, chosen so that its elastic energy equals the energy the parent
    /// stored in its contacts when it failed (after LIGGGHTS-PFM's `fix break/particle`,
    /// which caps the released overlap energy). Squeezed further, they resist with full
    /// Hertz stiffness. Off by default (the paper's full overlap force).
    pub energy_capped_release: bool,
    /// Reorder particles along a Morton curve at each pair-list rebuild, so that
    /// neighbours sit close in memory (as LIGGGHTS' `atom_modify sort`). Indices then
    /// change between steps; stable identities are in `ParticleStore::id`. Default: on.
    pub spatial_sort: bool,
}

impl Default for DemConfig {
    fn default() -> Self {
        Self {
            gravity: Vector::zeros(),
            damping: Damping::None,
            particle_friction: 0.0,
            time_step: TimeStep::default(),
            density_scaling: None,
            skin_fraction: 0.1,
            skin_steps: default_skin_steps(),
            skin_floor: 0.0,
            skin_cap: 0.0,
            skin_cap_crowd: 0,
            relist_limit: 0,
            fragment_release_time: 0.0,
            energy_capped_release: false,
            spatial_sort: true,
        }
    }
}

fn default_skin_steps() -> f64 {
    50.0
}

impl DemConfig {
    /// Sets gravity (m/s²).
    pub fn with_gravity(mut self, g: Vector) -> Self {
        self.gravity = g;
        self
    }
    /// Sets the damping model.
    pub fn with_damping(mut self, d: Damping) -> Self {
        self.damping = d;
        self
    }
    /// Sets particle–particle friction.
    pub fn with_friction(mut self, mu: f64) -> Self {
        self.particle_friction = mu;
        self
    }
    /// Sets the time-step rule.
    pub fn with_time_step(mut self, t: TimeStep) -> Self {
        self.time_step = t;
        self
    }
    /// Enables density scaling to `target_dt` (s).
    pub fn with_density_scaling(mut self, target_dt: f64) -> Self {
        self.density_scaling = Some(target_dt);
        self
    }
    /// Sets the fragment release time (s).
    pub fn with_fragment_release_time(mut self, t: f64) -> Self {
        self.fragment_release_time = t;
        self
    }
    /// Enables or disables the energy-capped fragment release.
    pub fn with_energy_capped_release(mut self, on: bool) -> Self {
        self.energy_capped_release = on;
        self
    }
    /// Enables or disables spatial reordering of the particles.
    pub fn with_spatial_sort(mut self, on: bool) -> Self {
        self.spatial_sort = on;
        self
    }
    /// Sets the Verlet skin fraction.
    pub fn with_skin_fraction(mut self, f: f64) -> Self {
        self.skin_fraction = f;
        self
    }
    /// Sets how many steps a moving particle's skin should last (0: no speed term).
    pub fn with_skin_steps(mut self, steps: f64) -> Self {
        self.skin_steps = steps;
        self
    }
    /// Sets the floor of the base skins as a fraction of the mean radius (0: off).
    pub fn with_skin_floor(mut self, floor: f64) -> Self {
        self.skin_floor = floor;
        self
    }
    /// Sets the largest skin as a multiple of each particle's radius (0: no cap).
    pub fn with_skin_cap(mut self, cap: f64) -> Self {
        self.skin_cap = cap;
        self
    }
    /// Sets the fines about a fine above which the skin cap applies (0: to every fine).
    pub fn with_skin_cap_crowd(mut self, fines: usize) -> Self {
        self.skin_cap_crowd = fines;
        self
    }
    /// Sets the most particles relisted on their own instead of a list build (0: off).
    pub fn with_relist_limit(mut self, particles: usize) -> Self {
        self.relist_limit = particles;
        self
    }
}
