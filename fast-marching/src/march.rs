//! The fast marching method (docs/math.md §6.2–6.4) and its options.

use crate::domain::Domain;
use crate::extend::Extension;
use crate::init::init_interface_impl;
use crate::queue::BucketQueue;

/// The accuracy of the upwind finite differences.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Order {
    /// First-order one-sided differences (Godunov / Rouy–Tourin).
    First,
    /// Second-order one-sided differences `(3T − 4T₁ + T₂)/(2h)` where the
    /// second upwind node is known and monotone, first order elsewhere.
    #[default]
    Second,
}

/// How [`init_interface`](crate::init_interface) sets the distance of an
/// interface node.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum InitMethod {
    /// docs/math.md §6.6 as in OpenVDB `InitSdf` and scikit-fmm:
    /// `|φ| = h / sqrt(Σ_d 1/δ_d²)` over the axes that have a crossing.
    /// Exact for planes whose interface nodes cross on every axis with a
    /// non-zero normal component, but an axis without a crossing
    /// contributes nothing, which overestimates the distance near oblique
    /// surfaces by up to `(1 − 1/√3) h ≈ 0.42 h`: first order in the max
    /// norm (measured on a sphere: max error ≈ 0.4 h at every resolution).
    #[default]
    Crossings,
    /// As `Crossings`, and every axis without a crossing contributes its
    /// slope `g_d` of φ₀ (central difference, one-sided at the domain
    /// edge) as `(g_d h / φ)²`, i.e. `|φ| = |φ₀| / |g|` with the one-sided
    /// slope towards the crossing on crossing axes: second order (measured
    /// on a sphere: max error ≈ 0.6 h²). Exact for linear φ₀.
    CrossingsAndSlopes,
}

/// Parameters of a march.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// Grid spacing `h` (the same along every axis); must be positive and
    /// finite. Default `1`.
    pub spacing: f32,
    /// Finite-difference order. Default [`Order::Second`].
    pub order: Order,
    /// Narrow-band half-width: the march stops once the smallest tentative
    /// distance exceeds it, so exactly the nodes whose distance is
    /// `<= max_distance` are computed. Default `f32::INFINITY` (march
    /// everything reachable).
    pub max_distance: f32,
    /// Magnitude written to every node that the march did not reach (beyond
    /// the band, or disconnected from the interface); signed marches give
    /// it the node's sign. Default `f32::INFINITY`.
    pub far_value: f32,
    /// Interface initialisation rule, used by the `init_interface` and
    /// `redistance` functions. Default [`InitMethod::Crossings`].
    pub init: InitMethod,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            spacing: 1.0,
            order: Order::Second,
            max_distance: f32::INFINITY,
            far_value: f32::INFINITY,
            init: InitMethod::Crossings,
        }
    }
}

impl Options {
    /// Default options with grid spacing `h`.
    pub fn new(spacing: f32) -> Self {
        Self {
            spacing,
            ..Self::default()
        }
    }

    /// Sets the finite-difference order.
    pub fn with_order(mut self, order: Order) -> Self {
        self.order = order;
        self
    }

    /// Sets the narrow-band half-width.
    pub fn with_max_distance(mut self, max_distance: f32) -> Self {
        self.max_distance = max_distance;
        self
    }

    /// Sets the value written to nodes that are not reached.
    pub fn with_far_value(mut self, far_value: f32) -> Self {
        self.far_value = far_value;
        self
    }

    /// Sets the interface initialisation rule.
    pub fn with_init(mut self, init: InitMethod) -> Self {
        self.init = init;
        self
    }

    pub(crate) fn check(&self) {
        assert!(
            self.spacing > 0.0 && self.spacing.is_finite(),
            "Options::spacing must be positive and finite, got {}",
            self.spacing
        );
        assert!(!self.max_distance.is_nan(), "Options::max_distance is NaN");
    }
}

/// Counts from one march.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MarchStats {
    /// Nodes given as known (frozen) on input.
    pub frozen: usize,
    /// Nodes accepted by the march (their distance was computed).
    pub accepted: usize,
    /// Heap insertions, stale entries included.
    pub pushes: usize,
}

// --- node state byte -------------------------------------------------------

const TRIAL: u8 = 1;
const KNOWN: u8 = 2;
const STATUS: u8 = 3;
/// The node is on the negative side (signed marches only).
const NEG: u8 = 4;
/// The node was known on input.
const FROZEN: u8 = 8;

/// Whether the value of a known neighbour with state `nb` may be used to
/// update a node with state `me`: it must be known and on the same side,
/// or frozen (the interface straddles both sides).
#[inline(always)]
fn usable(nb: u8, me: u8) -> bool {
    nb & KNOWN != 0 && ((nb ^ me) & NEG == 0 || nb & FROZEN != 0)
}

/// The value of a node as a distance seen from a node on side `neg`.
#[inline(always)]
fn seen(v: f32, neg: bool) -> f32 {
    if neg { -v } else { v }
}

// --- heap keys -------------------------------------------------------------

/// A total order on `f32` as `u32` (negative values below positive ones).
#[inline(always)]
fn order_bits(x: f32) -> u32 {
    let b = x.to_bits();
    if b & 0x8000_0000 != 0 {
        !b
    } else {
        b | 0x8000_0000
    }
}

/// Heap entry: distance bits in the high half, node index in the low half,
/// so one integer comparison orders by distance and breaks ties by index.
trait Key: Ord + Copy {
    fn pack(bits: u32, node: usize) -> Self;
    fn bits(self) -> u32;
    fn node(self) -> usize;
}

impl Key for u64 {
    #[inline(always)]
    fn pack(bits: u32, node: usize) -> Self {
        ((bits as u64) << 32) | node as u64
    }
    #[inline(always)]
    fn bits(self) -> u32 {
        (self >> 32) as u32
    }
    #[inline(always)]
    fn node(self) -> usize {
        (self & 0xffff_ffff) as usize
    }
}

impl Key for u128 {
    #[inline(always)]
    fn pack(bits: u32, node: usize) -> Self {
        ((bits as u128) << 64) | node as u128
    }
    #[inline(always)]
    fn bits(self) -> u32 {
        (self >> 64) as u32
    }
    #[inline(always)]
    fn node(self) -> usize {
        self as u64 as usize
    }
}

// --- local solver ----------------------------------------------------------

/// One axis term `α (T − t̃)²` of the discretised eikonal equation.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Term {
    /// `t̃`: `T₁` (first order) or `(4T₁ − T₂)/3` (second order).
    t: f64,
    /// `√α`: 1 (first order) or 3/2 (second order).
    sqrt_alpha: f64,
    /// The upwind neighbour `T₁` on this axis.
    nb: usize,
}

/// The solution of the local update at one node.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Update {
    pub(crate) value: f64,
    terms: [Term; 3],
    used: usize,
}

impl Update {
    /// The upwind neighbours used, with extension weights `√α_d (T − t̃_d)`
    /// (proportional to the one-sided derivative of `T` along each axis,
    /// i.e. `T − a_d` for first-order terms; docs/math.md §6.7).
    #[inline]
    fn upwind(&self) -> ([(usize, f32); 3], usize) {
        let mut out = [(0usize, 0.0f32); 3];
        for (o, t) in out.iter_mut().zip(&self.terms[..self.used]) {
            *o = (t.nb, (t.sqrt_alpha * (self.value - t.t)).max(0.0) as f32);
        }
        (out, self.used)
    }
}

/// Solves the upwind update at `node` from its usable known neighbours:
/// the unique `T` with `Σ_d α_d max(T − t̃_d, 0)² = h²` (docs/math.md §6.2/6.3;
/// the left side is increasing in `T`, so including the axes in order of
/// increasing `t̃` and stopping when the root is `<=` the next `t̃` finds
/// it). Returns `None` when no neighbour is usable.
#[inline]
pub(crate) fn solve<D: Domain + ?Sized>(
    domain: &D,
    cells: &[Cell],
    node: usize,
    second: bool,
    h: f64,
) -> Option<Update> {
    let me = cells[node].s;
    let neg = me & NEG != 0;
    let nbs = domain.neighbors(node);
    let mut terms = [Term::default(); 3];
    let mut n = 0usize;
    for axis in 0..3 {
        let mut best: Option<(usize, f32, bool)> = None;
        for (side, positive) in [false, true].into_iter().enumerate() {
            if let Some(nb) = nbs[2 * axis + side] {
                let c = cells[nb];
                if usable(c.s, me) {
                    let v = seen(c.v, neg);
                    if best.is_none_or(|(_, bv, _)| v < bv) {
                        best = Some((nb, v, positive));
                    }
                }
            }
        }
        let Some((nb, v, positive)) = best else {
            continue;
        };
        let mut term = Term {
            t: v as f64,
            sqrt_alpha: 1.0,
            nb,
        };
        if second {
            if let Some(nb2) = domain.neighbor(nb, axis, positive) {
                let c2 = cells[nb2];
                if usable(c2.s, me) {
                    let v2 = seen(c2.v, neg);
                    if v2 <= v {
                        term.t = (4.0 * v as f64 - v2 as f64) / 3.0;
                        term.sqrt_alpha = 1.5;
                    }
                }
            }
        }
        // Insertion by t̃ (stable: equal t̃ keep axis order).
        let mut at = n;
        while at > 0 && terms[at - 1].t > term.t {
            terms[at] = terms[at - 1];
            at -= 1;
        }
        terms[at] = term;
        n += 1;
    }
    if n == 0 {
        return None;
    }
    // Work relative to the smallest t̃ to avoid cancellation.
    let base = terms[0].t;
    let (mut sa, mut sb, mut sc) = (0.0f64, 0.0f64, -h * h);
    let mut u = 0.0;
    let mut used = 0;
    for k in 0..n {
        let a = terms[k].sqrt_alpha * terms[k].sqrt_alpha;
        let uk = terms[k].t - base;
        sa += a;
        sb += a * uk;
        sc += a * uk * uk;
        // sa u² − 2 sb u + sc = 0, larger root.
        let disc = (sb * sb - sa * sc).max(0.0);
        u = (sb + disc.sqrt()) / sa;
        used = k + 1;
        if k + 1 == n || u <= terms[k + 1].t - base {
            break;
        }
    }
    Some(Update {
        value: base + u,
        terms,
        used,
    })
}

// --- the marcher -----------------------------------------------------------

/// A node's value and state byte side by side: a march reads both of every neighbour it
/// looks at, so one cache line serves both.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Cell {
    v: f32,
    s: u8,
}

/// Reusable working memory for marches (a state byte per node and the
/// heap). Reusing one `Marcher` across many marches avoids reallocating;
/// the free functions of this crate create a temporary one.
#[derive(Debug, Default, Clone)]
pub struct Marcher {
    cells: Vec<Cell>,
    heap: BucketQueue<u64>,
}

impl Marcher {
    /// An empty marcher; memory is allocated on first use.
    pub fn new() -> Self {
        Self::default()
    }

    /// Unsigned march: see [`march_with`](crate::march_with).
    pub fn march<D: Domain + ?Sized, E: Extension>(
        &mut self,
        domain: &D,
        values: &mut [f32],
        known: &[bool],
        options: &Options,
        mut extension: E,
    ) -> MarchStats {
        self.run(domain, values, known, options, false, &mut extension)
    }

    /// Signed march: see [`march_signed_with`](crate::march_signed_with).
    pub fn march_signed<D: Domain + ?Sized, E: Extension>(
        &mut self,
        domain: &D,
        phi: &mut [f32],
        frozen: &[bool],
        options: &Options,
        mut extension: E,
    ) -> MarchStats {
        self.run(domain, phi, frozen, options, true, &mut extension)
    }

    /// Interface initialisation followed by a signed march: see
    /// [`redistance_with`](crate::redistance_with).
    pub fn redistance<D: Domain + ?Sized, E: Extension>(
        &mut self,
        domain: &D,
        phi: &mut [f32],
        options: &Options,
        mut extension: E,
    ) -> MarchStats {
        options.check();
        let frozen = init_interface_impl(domain, phi, options, &mut extension);
        self.run(domain, phi, &frozen, options, true, &mut extension)
    }

    fn run<D: Domain + ?Sized, E: Extension>(
        &mut self,
        domain: &D,
        values: &mut [f32],
        known: &[bool],
        options: &Options,
        signed: bool,
        extension: &mut E,
    ) -> MarchStats {
        options.check();
        let len = domain.len();
        assert_eq!(values.len(), len, "values length does not match the domain");
        assert_eq!(known.len(), len, "known length does not match the domain");
        extension.check_len(len);
        if len <= u32::MAX as usize {
            let mut heap = std::mem::take(&mut self.heap);
            let stats = run_with_heap(
                domain,
                values,
                known,
                options,
                signed,
                extension,
                &mut self.cells,
                &mut heap,
            );
            self.heap = heap;
            stats
        } else {
            let mut heap = BucketQueue::<u128>::default();
            run_with_heap(
                domain,
                values,
                known,
                options,
                signed,
                extension,
                &mut self.cells,
                &mut heap,
            )
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn run_with_heap<D: Domain + ?Sized, E: Extension, K: Key>(
    domain: &D,
    values: &mut [f32],
    known: &[bool],
    options: &Options,
    signed: bool,
    extension: &mut E,
    cells: &mut Vec<Cell>,
    heap: &mut BucketQueue<K>,
) -> MarchStats {
    let len = domain.len();
    let h = options.spacing as f64;
    let second = options.order == Order::Second;
    let max = options.max_distance;
    let mut stats = MarchStats::default();

    cells.clear();
    cells.extend(values.iter().zip(known).map(|(&v, &k)| {
        let neg = if signed && v < 0.0 { NEG } else { 0 };
        let s = if k { neg | KNOWN | FROZEN } else { neg };
        Cell { v, s }
    }));
    heap.reset(max);

    // Seed: every non-known neighbour of a frozen node, computed once from
    // all frozen neighbours.
    for node in 0..len {
        if cells[node].s & FROZEN == 0 {
            continue;
        }
        stats.frozen += 1;
        for nb in domain.neighbors(node).into_iter().flatten() {
            if cells[nb].s & STATUS != 0 {
                continue;
            }
            if let Some(up) = solve(domain, cells, nb, second, h) {
                let t = up.value as f32;
                let c = &mut cells[nb];
                c.v = seen(t, c.s & NEG != 0);
                c.s |= TRIAL;
                if t <= max {
                    heap.push(t, K::pack(order_bits(t), nb));
                    stats.pushes += 1;
                }
            }
        }
    }

    while let Some(key) = heap.pop() {
        let node = key.node();
        let st = cells[node].s;
        if st & KNOWN != 0 {
            continue;
        }
        let neg = st & NEG != 0;
        if key.bits() != order_bits(seen(cells[node].v, neg)) {
            continue; // stale: the value changed after this entry was pushed
        }
        cells[node].s = (st & !STATUS) | KNOWN;
        stats.accepted += 1;
        if E::ACTIVE {
            if let Some(up) = solve(domain, cells, node, second, h) {
                let (upwind, n) = up.upwind();
                extension.extend(node, &upwind[..n]);
            }
        }
        for nb in domain.neighbors(node).into_iter().flatten() {
            let Cell { v: nv, s } = cells[nb];
            if s & KNOWN != 0 {
                continue;
            }
            let Some(up) = solve(domain, cells, nb, second, h) else {
                continue;
            };
            let t = up.value as f32;
            let nneg = s & NEG != 0;
            if s & TRIAL != 0 && seen(nv, nneg).to_bits() == t.to_bits() {
                continue;
            }
            cells[nb] = Cell {
                v: seen(t, nneg),
                s: s | TRIAL,
            };
            if t <= max {
                heap.push(t, K::pack(order_bits(t), nb));
                stats.pushes += 1;
            }
        }
    }

    let far = options.far_value;
    for (v, c) in values.iter_mut().zip(cells.iter()) {
        *v = if c.s & KNOWN == 0 {
            seen(far, c.s & NEG != 0)
        } else {
            c.v
        };
    }
    stats
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DenseGrid;

    fn cells(values: &[f32], state: &[u8]) -> Vec<Cell> {
        values
            .iter()
            .zip(state)
            .map(|(&v, &s)| Cell { v, s })
            .collect()
    }

    #[test]
    fn order_bits_is_monotone() {
        let xs = [
            -f32::INFINITY,
            -3.0,
            -0.5,
            -0.0,
            0.0,
            1e-30,
            0.5,
            2.0,
            f32::INFINITY,
        ];
        for w in xs.windows(2) {
            assert!(order_bits(w[0]) < order_bits(w[1]), "{w:?}");
        }
    }

    #[test]
    fn keys_pack_and_unpack() {
        let k = u64::pack(order_bits(1.5), 12345);
        assert_eq!(k.node(), 12345);
        assert_eq!(k.bits(), order_bits(1.5));
        let k = u128::pack(order_bits(1.5), usize::MAX);
        assert_eq!(k.node(), usize::MAX);
        assert!(u64::pack(5, 9) < u64::pack(6, 0));
        assert!(u64::pack(5, 1) < u64::pack(5, 2));
    }

    #[test]
    fn local_solver_cases() {
        // A 3x3x3 grid, centre node 13; neighbours set known by hand.
        let g = DenseGrid::new([3, 3, 3]);
        let h = 1.0;
        let mut values = vec![0.0f32; 27];
        let mut state = vec![0u8; 27];
        let set = |values: &mut Vec<f32>, state: &mut Vec<u8>, c: [usize; 3], v: f32| {
            let i = g.index(c);
            values[i] = v;
            state[i] = KNOWN;
        };
        // One term.
        set(&mut values, &mut state, [0, 1, 1], 0.0);
        let up = solve(&g, &cells(&values, &state), 13, false, h).unwrap();
        assert_eq!(up.value, 1.0);
        // Two equal terms: a + h/sqrt(2).
        set(&mut values, &mut state, [1, 0, 1], 0.0);
        let up = solve(&g, &cells(&values, &state), 13, false, h).unwrap();
        assert!((up.value - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12);
        // Three equal terms: a + h/sqrt(3).
        set(&mut values, &mut state, [1, 1, 0], 0.0);
        let up = solve(&g, &cells(&values, &state), 13, false, h).unwrap();
        assert!((up.value - 1.0 / 3f64.sqrt()).abs() < 1e-12);
        // A far neighbour is not used: a2 - a1 > h.
        set(&mut values, &mut state, [1, 0, 1], 5.0);
        set(&mut values, &mut state, [1, 1, 0], 5.0);
        let up = solve(&g, &cells(&values, &state), 13, false, h).unwrap();
        assert_eq!(up.value, 1.0);
        assert_eq!(up.used, 1);
        // Two terms, unequal: (0.5 + sqrt(2 - 0.25)) / 2 for a = 0, 0.5.
        set(&mut values, &mut state, [1, 0, 1], 0.5);
        let up = solve(&g, &cells(&values, &state), 13, false, h).unwrap();
        assert!((up.value - 0.5 * (0.5 + 1.75f64.sqrt())).abs() < 1e-12);
        // The smaller of the two neighbours on an axis is used.
        set(&mut values, &mut state, [2, 1, 1], -1.0);
        let up = solve(&g, &cells(&values, &state), 13, false, h).unwrap();
        assert_eq!(up.value, 0.0);
    }

    #[test]
    fn second_order_line_is_exact() {
        // T1 = 2, T2 = 1 along x: T = (4*2 - 1)/3 + 2/3 = 3.
        let g = DenseGrid::new([3, 1, 1]);
        let values = vec![1.0f32, 2.0, 0.0];
        let state = vec![KNOWN, KNOWN, 0];
        let up = solve(&g, &cells(&values, &state), 2, true, 1.0).unwrap();
        assert!((up.value - 3.0).abs() < 1e-12);
        // Not monotone (T2 > T1): falls back to first order.
        let values = vec![2.5f32, 2.0, 0.0];
        let up = solve(&g, &cells(&values, &state), 2, true, 1.0).unwrap();
        assert!((up.value - 3.0).abs() < 1e-12);
        assert_eq!(up.terms[0].sqrt_alpha, 1.0);
    }
}
