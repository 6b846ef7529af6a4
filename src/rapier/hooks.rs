//! The contact-pair filter that switches rapier's own contact response off for grains in
//! the `rapier-hertz` variant.

use super::index::GrainIndex;
use rapier3d_f64::geometry::SolverFlags;
use rapier3d_f64::pipeline::{ContactModificationContext, PairFilterContext, PhysicsHooks};

/// Filters out every contact pair that involves a grain, so that rapier computes no
/// manifold and no constraint for it (the pair stays in the narrow phase's graph, which
/// is what the Hertz forces use as their candidate list); every other pair is passed to
/// the app's own hooks.
pub struct GrainContactFilter<'a> {
    pub(crate) grains: &'a GrainIndex,
    pub(crate) inner: &'a dyn PhysicsHooks,
}

impl PhysicsHooks for GrainContactFilter<'_> {
    fn filter_contact_pair(&self, context: &PairFilterContext) -> Option<SolverFlags> {
        if self.grains.contains(context.collider1) || self.grains.contains(context.collider2) {
            return None;
        }
        self.inner.filter_contact_pair(context)
    }

    fn filter_intersection_pair(&self, context: &PairFilterContext) -> bool {
        self.inner.filter_intersection_pair(context)
    }

    fn modify_solver_contacts(&self, context: &mut ContactModificationContext) {
        self.inner.modify_solver_contacts(context)
    }
}
