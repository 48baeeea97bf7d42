//! The sampler's counters: the cost model made visible (docs/design.md, "Cost model").

use serde::Serialize;

/// Cells per octree level (cell edge 4096 down to 2 voxels).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct LevelCounters {
    /// Cell edge in voxels.
    pub size: u32,
    /// Cells whose bounds were computed.
    pub visited: u64,
    /// Cells proven outside the band and outside the surface: nothing stored.
    pub outside: u64,
    /// Cells proven inside and beyond the band: inside tiles.
    pub inside: u64,
    /// Cells the bounds could not decide: subdivided (or evaluated, at a leaf).
    pub straddling: u64,
}

/// Everything the sampler counts. Sums of per-cell counts, so independent of thread count.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Counters {
    /// Per level, coarsest first (4096 … 2; 4 and 2 are the sub-leaf culling levels).
    pub levels: Vec<LevelCounters>,
    /// Leaves whose voxels were evaluated.
    pub leaves_evaluated: u64,
    /// Point evaluations of the field (voxels).
    pub field_evaluations: u64,
    /// Point evaluations of colour and part (with the field): the evaluated voxels that can
    /// be interface voxels of the narrow band, about a third of `field_evaluations`.
    pub attribute_evaluations: u64,
    /// Primitive evaluations of the attribute pass (not in `primitive_evaluations`, which
    /// with `supporting_primitives` describes the field evaluations).
    pub attribute_primitive_evaluations: u64,
    /// Primitive evaluations (each point × each primitive of its pruned program).
    pub primitive_evaluations: u64,
    /// Σ over evaluated voxels of the number of primitives whose support holds the voxel.
    pub supporting_primitives: u64,
    /// Interval (bounds) evaluations of a program over a box.
    pub interval_evaluations: u64,
    /// Σ over evaluated leaves of their pruned program's primitive count.
    pub leaf_program_primitives: u64,
}

impl Counters {
    /// Counters with one zeroed entry per level from 4096 down to 2.
    pub fn new() -> Counters {
        Counters {
            levels: (1..=12)
                .rev()
                .map(|k| LevelCounters {
                    size: 1 << k,
                    ..Default::default()
                })
                .collect(),
            ..Default::default()
        }
    }

    /// The entry of cells of edge `size`.
    pub fn level_mut(&mut self, size: u32) -> &mut LevelCounters {
        let k = 12 - size.trailing_zeros() as usize;
        &mut self.levels[k]
    }

    /// Adds another set of counters (same levels).
    pub fn add(&mut self, o: &Counters) {
        for (a, b) in self.levels.iter_mut().zip(&o.levels) {
            a.visited += b.visited;
            a.outside += b.outside;
            a.inside += b.inside;
            a.straddling += b.straddling;
        }
        self.leaves_evaluated += o.leaves_evaluated;
        self.field_evaluations += o.field_evaluations;
        self.attribute_evaluations += o.attribute_evaluations;
        self.attribute_primitive_evaluations += o.attribute_primitive_evaluations;
        self.primitive_evaluations += o.primitive_evaluations;
        self.supporting_primitives += o.supporting_primitives;
        self.interval_evaluations += o.interval_evaluations;
        self.leaf_program_primitives += o.leaf_program_primitives;
    }

    /// Mean primitives evaluated per field evaluation.
    pub fn primitives_per_evaluation(&self) -> f64 {
        self.primitive_evaluations as f64 / self.field_evaluations.max(1) as f64
    }

    /// Mean number of primitives whose support holds an evaluated voxel.
    pub fn supporting_per_evaluation(&self) -> f64 {
        self.supporting_primitives as f64 / self.field_evaluations.max(1) as f64
    }
}
