//! The force and body stages of a step as one sweep over chunks of bodies, so that a chunk's
//! bodies are advanced right after its contact forces, while its data is still in cache.
//!
//! Why it is exact: a pebble's own row holds only partners with larger indices, so the forces of
//! chunk c read the kinematics of pebbles >= c's first pebble and write only c's rows; and the
//! body stage of c needs the slots of the rows that refer to c's pebbles (its own rows and those
//! of earlier pebbles). The pebbles' new kinematics go into separate arrays (swapped in after
//! the sweep), so no force kernel ever sees a moved pebble.
//!
//! In parallel the chunks are cut into contiguous strips (by work), one task each: a strip runs
//! forces then bodies chunk after chunk, except for the chunks that rows of an earlier strip
//! refer to (its first one or two). Where the strips run at once, one per thread, they trade:
//! a strip first runs the forces of its tail (the chunks whose rows reach the next strip) and
//! hands the next strip those slots' forces, and runs the bodies of its own head chunks last,
//! with what the previous strip handed it. What is left (a chunk reached from two strips back,
//! or strips that do not run at once) is advanced in a second pass once every strip is done.
//! No float depends on the strips or the threads: the results are bitwise the same for any
//! number.

use crate::body::Particles;
use crate::contact::store::{PairSlot, WallSlot};
use crate::contact::{ContactStore, DeferredWork, MaterialTable};
use crate::forces::{ChunkRows, ForceStage, PebbleAccum, PebbleView};
use crate::integrate::{BodyChunk, BodyEnergy, BodyStage, HandedSlot};
use crate::math::{Real, Vec2};
use crate::slices::{pick, split_at_ends};
use crate::state::BodyDamping;
use crate::wall::WallSet;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

/// Bodies per chunk (fixed: the energy sums run chunk by chunk).
pub const BODY_CHUNK: usize = 256;

/// The pebbles' kinematics after the step, swapped with the state's after the sweep.
#[derive(Debug, Default)]
pub(crate) struct NextKinematics {
    pos: Vec<Vec2>,
    vel: Vec<Vec2>,
    omega: Vec<Real>,
}

/// What the sweep needs besides the particles and the contacts.
pub(crate) struct SweepParams<'a> {
    pub materials: &'a MaterialTable,
    pub walls: &'a WallSet,
    pub gravity: Vec2,
    pub damping: BodyDamping,
    pub dt: Real,
    pub track_energy: bool,
    pub batched: bool,
    /// Whether any body carries an applied load or moment other than +0.0.
    pub applied_loads: bool,
    /// Whether every pebble sits at its body's centre (offset 0: single disks).
    pub centred_pebbles: bool,
    /// The bonds' force on each body (empty without bonds).
    pub bond_force: &'a [Vec2],
    /// The bonds' moment on each body (empty without bonds).
    pub bond_torque: &'a [Real],
}

/// One strip's share of every array the sweep writes.
struct Strip<'a> {
    /// First and one-past-last chunk.
    chunks: std::ops::Range<usize>,
    /// What it trades with its neighbours (nothing where the strips do not run at once).
    plan: StripPlan,
    /// The hand-over from the previous strip (for `plan.head`) ...
    receive: Option<&'a Handoff>,
    /// ... and to the next (of `plan.tail`).
    publish: Option<&'a Handoff>,
    pair_slots: &'a mut [PairSlot],
    deferred: &'a mut [DeferredWork],
    wall_slots: &'a mut [WallSlot],
    pebble_force: &'a mut [Vec2],
    pebble_torque: &'a mut [Real],
    next_pos: &'a mut [Vec2],
    next_vel: &'a mut [Vec2],
    next_omega: &'a mut [Real],
    pos: &'a mut [Vec2],
    angle: &'a mut [Real],
    vel: &'a mut [Vec2],
    omega: &'a mut [Real],
    force: &'a mut [Vec2],
    torque: &'a mut [Real],
}

/// The first chunk of each of `n_strips` strips (and the chunk count at the end), cut so that
/// the strips' work is as even as whole chunks allow: a chunk's work counted as its pebbles
/// (body stage) plus its pair slots (force stage; per item the two cost about the same on the
/// settled bed) plus its wall slots. Every strip gets at least one chunk (`n_strips` <= chunks).
/// Only the work's split depends on this, no float: the results are the same for any cut.
fn balanced_strips(
    pebble_of_chunk: &[usize],
    pair_start: &[u32],
    wall_start: &[u32],
    n_strips: usize,
) -> Vec<usize> {
    let n_chunks = pebble_of_chunk.len() - 1;
    let work_before = |c: usize| {
        let p = pebble_of_chunk[c];
        p + pair_start[p] as usize + wall_start[p] as usize
    };
    let total = work_before(n_chunks);
    let mut starts = Vec::with_capacity(n_strips + 1);
    starts.push(0);
    let mut c = 0;
    for s in 1..n_strips {
        let target = total * s / n_strips;
        // The boundary nearest the target that leaves a chunk for each strip on either side.
        let (lowest, highest) = (c + 1, n_chunks - (n_strips - s));
        c = lowest.max(c);
        while c < highest && work_before(c + 1) <= target {
            c += 1;
        }
        if c < highest
            && work_before(c) <= target
            && target - work_before(c) > work_before(c + 1) - target
        {
            c += 1;
        }
        starts.push(c);
    }
    starts.push(n_chunks);
    starts
}

/// What one step's sweep found: the bodies' energy terms and maxima, the contacts' energy terms
/// (zero without energy tracking) and the wall-clock seconds of the second pass.
pub(crate) struct SweepResult {
    pub bodies: BodyEnergy,
    pub contacts: PebbleAccum,
    pub second_pass_s: f64,
}

/// Runs the force and body stages of one step.
pub(crate) fn forces_and_bodies(
    particles: &mut Particles,
    store: &mut ContactStore,
    params: &SweepParams,
    next: &mut NextKinematics,
) -> SweepResult {
    let n_pebbles = particles.pebbles.len();
    let n_bodies = particles.bodies.len();
    crate::forces::prepare_energy(store, params.track_energy);
    if n_bodies == 0 {
        return SweepResult {
            bodies: BodyEnergy::default(),
            contacts: PebbleAccum::default(),
            second_pass_s: 0.0,
        };
    }
    next.pos.resize(n_pebbles, Vec2::zeros());
    next.vel.resize(n_pebbles, Vec2::zeros());
    next.omega.resize(n_pebbles, 0.0);

    let n_chunks = n_bodies.div_ceil(BODY_CHUNK);
    let b = &mut particles.bodies;
    let p = &mut particles.pebbles;
    let pebble_start = &b.pebble_start;
    // Chunk c: bodies [c B, (c + 1) B), pebbles [pebble_of_chunk[c], pebble_of_chunk[c + 1]).
    let pebble_of_chunk: Vec<usize> = (0..=n_chunks)
        .map(|c| pebble_start[(c * BODY_CHUNK).min(n_bodies)] as usize)
        .collect();
    let threads = rayon::current_num_threads();
    let n_strips = threads.clamp(1, n_chunks.max(1));

    let pairs = &mut store.pairs;
    let (pair_start, wall_start) = (&pairs.start, &store.walls.start);
    let strip_starts = balanced_strips(&pebble_of_chunk, pair_start, wall_start, n_strips);
    let (lower_start, lower_slot) = (&pairs.lower_start, &pairs.lower_slot);
    // The reach only where it belongs to this list (empty otherwise: the exact test then).
    let reach: &[u32] = if pairs.reach.len() == lower_start.len() {
        &pairs.reach
    } else {
        &[]
    };
    let forces = ForceStage::new(
        PebbleView {
            pos: &p.pos,
            vel: &p.vel,
            omega: &p.omega,
            radius: &p.radius,
            material: &p.material,
            body: &p.body,
        },
        &b.mass,
        params.materials,
        params.walls,
        pair_start,
        wall_start,
        store.dt_previous,
        params.dt,
        params.track_energy,
        params.batched,
    );
    let bodies = BodyStage {
        mass: &b.mass,
        inertia: &b.inertia,
        fixed: &b.fixed,
        applied_force: if params.applied_loads {
            &b.applied_force
        } else {
            &[]
        },
        applied_torque: if params.applied_loads {
            &b.applied_torque
        } else {
            &[]
        },
        bond_force: params.bond_force,
        bond_torque: params.bond_torque,
        pebble_start,
        lower_start,
        lower_slot,
        reach,
        offsets: if params.centred_pebbles {
            &[]
        } else {
            &p.offset
        },
        pebble_pos: &p.pos,
        built: &store.pos_at_build,
        gravity: params.gravity,
        damping: params.damping,
        dt: params.dt,
        track_energy: params.track_energy,
    };

    // Cut every written array into strips.
    let strip_ends = |of: &dyn Fn(usize) -> usize| -> Vec<usize> {
        (1..=n_strips).map(|s| of(strip_starts[s])).collect()
    };
    let pebble_ends = strip_ends(&|c| pebble_of_chunk[c]);
    let body_ends = strip_ends(&|c| (c * BODY_CHUNK).min(n_bodies));
    let pair_ends = strip_ends(&|c| pair_start[pebble_of_chunk[c]] as usize);
    let wall_ends = strip_ends(&|c| wall_start[pebble_of_chunk[c]] as usize);
    let energy = params.track_energy;
    let none = vec![0; n_strips];
    // The strips trade rows only where they run at once, one per thread (else one might wait
    // for another queued behind it on its own thread), and with the pair list's reach.
    let trading = strips_run_at_once(n_strips) && !reach.is_empty();
    let plans = if trading {
        plan_trades(&strip_starts, &pebble_of_chunk, reach)
    } else {
        vec![StripPlan::default(); n_strips]
    };
    let handoffs: Vec<Handoff> = (0..n_strips).map(|_| Handoff::default()).collect();
    let strips: Vec<Strip> = {
        let mut pair_slots = split_at_ends(&mut pairs.slots, &pair_ends).into_iter();
        let mut deferred =
            split_at_ends(&mut pairs.deferred, if energy { &pair_ends } else { &none }).into_iter();
        let mut wall_slots = split_at_ends(&mut store.walls.slots, &wall_ends).into_iter();
        let mut pf = split_at_ends(&mut p.force, &pebble_ends).into_iter();
        let mut pt = split_at_ends(&mut p.torque, &pebble_ends).into_iter();
        let mut np = split_at_ends(&mut next.pos, &pebble_ends).into_iter();
        let mut nv = split_at_ends(&mut next.vel, &pebble_ends).into_iter();
        let mut nw = split_at_ends(&mut next.omega, &pebble_ends).into_iter();
        let mut pos = split_at_ends(&mut b.pos, &body_ends).into_iter();
        let mut angle = split_at_ends(&mut b.angle, &body_ends).into_iter();
        let mut vel = split_at_ends(&mut b.vel, &body_ends).into_iter();
        let mut omega = split_at_ends(&mut b.omega, &body_ends).into_iter();
        let mut force = split_at_ends(&mut b.force, &body_ends).into_iter();
        let mut torque = split_at_ends(&mut b.torque, &body_ends).into_iter();
        (0..n_strips)
            .map(|s| Strip {
                chunks: strip_starts[s]..strip_starts[s + 1],
                receive: (!plans[s].head.is_empty()).then(|| &handoffs[s]),
                publish: plans
                    .get(s + 1)
                    .is_some_and(|next| !next.head.is_empty())
                    .then(|| &handoffs[s + 1]),
                plan: plans[s].clone(),
                pair_slots: pair_slots.next().unwrap(),
                deferred: deferred.next().unwrap(),
                wall_slots: wall_slots.next().unwrap(),
                pebble_force: pf.next().unwrap(),
                pebble_torque: pt.next().unwrap(),
                next_pos: np.next().unwrap(),
                next_vel: nv.next().unwrap(),
                next_omega: nw.next().unwrap(),
                pos: pos.next().unwrap(),
                angle: angle.next().unwrap(),
                vel: vel.next().unwrap(),
                omega: omega.next().unwrap(),
                force: force.next().unwrap(),
                torque: torque.next().unwrap(),
            })
            .collect()
    };
    let strip_results = run_strips_on_own_threads(strips, |strip| {
        run_strip(&forces, &bodies, strip, &pebble_of_chunk, n_bodies, energy)
    });
    let mut energies = Vec::with_capacity(n_chunks);
    let mut deferred_chunks = Vec::new();
    // In chunk order (the strips are in chunk order): the sum does not depend on the strips.
    let mut contacts = PebbleAccum::default();
    for r in strip_results {
        energies.extend(r.done);
        deferred_chunks.extend(r.left);
        contacts = r.contact_energy.into_iter().fold(contacts, |a, e| a + e);
    }

    // Second pass: the chunks that rows of an earlier strip refer to, now that every row is done.
    let second_pass = std::time::Instant::now();
    if !deferred_chunks.is_empty() {
        let pebble_ranges: Vec<_> = deferred_chunks
            .iter()
            .map(|&c| pebble_of_chunk[c]..pebble_of_chunk[c + 1])
            .collect();
        let body_ranges: Vec<_> = deferred_chunks
            .iter()
            .map(|&c| c * BODY_CHUNK..((c + 1) * BODY_CHUNK).min(n_bodies))
            .collect();
        let mut pos = pick(&mut b.pos, &body_ranges).into_iter();
        let mut angle = pick(&mut b.angle, &body_ranges).into_iter();
        let mut vel = pick(&mut b.vel, &body_ranges).into_iter();
        let mut omega = pick(&mut b.omega, &body_ranges).into_iter();
        let mut force = pick(&mut b.force, &body_ranges).into_iter();
        let mut torque = pick(&mut b.torque, &body_ranges).into_iter();
        let mut pf = pick(&mut p.force, &pebble_ranges).into_iter();
        let mut pt = pick(&mut p.torque, &pebble_ranges).into_iter();
        let mut np = pick(&mut next.pos, &pebble_ranges).into_iter();
        let mut nv = pick(&mut next.vel, &pebble_ranges).into_iter();
        let mut nw = pick(&mut next.omega, &pebble_ranges).into_iter();
        let chunks: Vec<(usize, BodyChunk)> = deferred_chunks
            .iter()
            .map(|&c| {
                let chunk = BodyChunk {
                    first_body: c * BODY_CHUNK,
                    pos: pos.next().unwrap(),
                    angle: angle.next().unwrap(),
                    vel: vel.next().unwrap(),
                    omega: omega.next().unwrap(),
                    force: force.next().unwrap(),
                    torque: torque.next().unwrap(),
                    pebble_force: pf.next().unwrap(),
                    pebble_torque: pt.next().unwrap(),
                    next_pos: np.next().unwrap(),
                    next_vel: nv.next().unwrap(),
                    next_omega: nw.next().unwrap(),
                };
                (c, chunk)
            })
            .collect();
        let slots = &pairs.slots;
        let late: Vec<(usize, BodyEnergy)> = chunks
            .into_par_iter()
            .map(|(c, chunk)| (c, bodies.chunk(chunk, slots, 0, &[]).0))
            .collect();
        energies.extend(late);
    }
    let second_pass_s = second_pass.elapsed().as_secs_f64();
    std::mem::swap(&mut p.pos, &mut next.pos);
    std::mem::swap(&mut p.vel, &mut next.vel);
    std::mem::swap(&mut p.omega, &mut next.omega);
    // In chunk order (strips do their head chunks last, the second pass comes after them): the
    // sums do not depend on the strips.
    energies.sort_unstable_by_key(|e| e.0);
    let energy = energies
        .into_iter()
        .fold(BodyEnergy::default(), |a, (_, e)| a + e);
    SweepResult {
        bodies: energy,
        contacts,
        second_pass_s,
    }
}

/// What a strip did: its advanced chunks with their body energy terms, the chunks left for the
/// second pass, and each chunk's contact energy terms (in chunk order; empty without energy
/// tracking).
struct StripResult {
    done: Vec<(usize, BodyEnergy)>,
    left: Vec<usize>,
    contact_energy: Vec<PebbleAccum>,
}

/// Runs strip `s` on thread `s` of the current pool when there is one strip per thread, so that
/// a strip's data stays in its core's cache from step to step (work stealing would hand the
/// strips to whichever thread comes first, and the data would move between the cores); the
/// results in strip order.
///
/// No thread falls asleep between the strips of two steps: a strip done waits, awake, for the
/// others (at most [`WAIT_FOR_STRIPS`]), and after the strips the other threads wait, awake, for
/// the next call (at most [`WAIT_AWAKE`]); not where the pool has more threads than cores. A rayon worker with nothing to do soon sleeps, and on this project's
/// 2-core virtual machine waking it took 10-40 us at the start of a step and as long again at
/// its end, a fifth of a 2-thread step.
fn run_strips_on_own_threads<T: Send, R: Send>(
    strips: Vec<T>,
    run: impl Fn(T) -> R + Sync + Send,
) -> Vec<R> {
    if !strips_run_at_once(strips.len()) {
        return strips.into_par_iter().map(run).collect();
    }
    let n_strips = strips.len();
    let cells: Vec<std::sync::Mutex<Option<T>>> = strips
        .into_iter()
        .map(|s| std::sync::Mutex::new(Some(s)))
        .collect();
    let finished = AtomicUsize::new(0);
    let awake = wait_awake_here();
    STRIPS_HANDED_OUT.fetch_add(1, Ordering::Release);
    let results = rayon::broadcast(|ctx| {
        let strip = cells[ctx.index()]
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .take()
            .expect("one strip per thread, each taken once");
        let result = {
            // Counted even if the strip panics (then nobody waits for it).
            let _count = CountOnDrop(&finished);
            run(strip)
        };
        if awake {
            wait_awake(
                || finished.load(Ordering::Acquire) == n_strips,
                WAIT_FOR_STRIPS,
            );
        }
        result
    });
    if awake {
        keep_workers_awake();
    }
    results
}

/// Whether [`run_strips_on_own_threads`] runs `n_strips` strips at once, one per thread.
fn strips_run_at_once(n_strips: usize) -> bool {
    n_strips > 1 && n_strips == rayon::current_num_threads()
}

/// Whether threads wait awake: only when the pool has no more threads than the machine has
/// cores (else a waiting thread would hold a core that a working one needs).
fn wait_awake_here() -> bool {
    static CORES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    let cores = *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    rayon::current_num_threads() <= cores
}

/// Waits, awake, until `done` or for `limit`; yields the core at each turn, so that a thread
/// that the machine's scheduler has put on the same core gets it.
fn wait_awake(done: impl Fn() -> bool, limit: std::time::Duration) {
    let start = std::time::Instant::now();
    while !done() && start.elapsed() < limit {
        std::thread::yield_now();
    }
}

/// How long a thread done with its strip waits, awake, for the others (then rayon's latch
/// takes over): far longer than a wake-up, short against a large system's strip.
const WAIT_FOR_STRIPS: std::time::Duration = std::time::Duration::from_millis(1);

/// How long the other threads wait, awake, for the next strips: longer than the sequential
/// part of a step (~30 us), shorter than a neighbour-list rebuild, with which they may help.
const WAIT_AWAKE: std::time::Duration = std::time::Duration::from_micros(150);

/// Counts the hand-outs of strips; a new one releases the threads waiting since the last.
/// (Shared by every pool: a hand-out in another pool only ends a wait early.)
static STRIPS_HANDED_OUT: AtomicU64 = AtomicU64::new(0);

/// Adds one to its counter when dropped.
struct CountOnDrop<'a>(&'a AtomicUsize);

impl Drop for CountOnDrop<'_> {
    fn drop(&mut self) {
        self.0.fetch_add(1, Ordering::Release);
    }
}

/// Keeps the pool's threads other than the caller busy until the next hand-out of strips or
/// for [`WAIT_AWAKE`], whichever comes first.
fn keep_workers_awake() {
    let handed_out = STRIPS_HANDED_OUT.load(Ordering::Acquire);
    let caller = rayon::current_thread_index();
    rayon::spawn_broadcast(move |ctx| {
        if Some(ctx.index()) == caller {
            return;
        }
        wait_awake(
            || STRIPS_HANDED_OUT.load(Ordering::Acquire) != handed_out,
            WAIT_AWAKE,
        );
    });
}

/// What a strip does out of the plain chunk order, so that the chunks at its start need no
/// second pass: the previous strip hands over the rows that refer to them.
#[derive(Debug, Clone, Default, PartialEq)]
struct StripPlan {
    /// Chunks whose forces run first, before all the others: their rows may refer to the next
    /// strip's `head`, and go to it as soon as they are done.
    tail: std::ops::Range<usize>,
    /// The next strip's head pebbles, whose lower slots in this strip it hands over.
    next_head_pebbles: std::ops::Range<usize>,
    /// Chunks whose rows of earlier strips are all in the previous strip's rows: their body
    /// stage runs at the strip's end, with what the previous strip handed over.
    head: std::ops::Range<usize>,
}

/// The trades of each strip (`strip_starts`: first chunk of each strip, then the chunk count),
/// from the pair list's `reach`: chunk c of strip s (first pebble p0) is taken to be referred
/// to by a row before the strip if `reach[p0] >= first pebble of c` (a superset: `reach` is a
/// running maximum, so one long pair makes every later chunk look reached, which costs only
/// work); such a chunk is a head chunk if no row before the previous strip reaches it (else it
/// is left for the second pass).
fn plan_trades(strip_starts: &[usize], pebble_of_chunk: &[usize], reach: &[u32]) -> Vec<StripPlan> {
    let n_strips = strip_starts.len() - 1;
    let mut plans = vec![StripPlan::default(); n_strips];
    for s in 1..n_strips {
        let (chunks, p0) = (
            strip_starts[s]..strip_starts[s + 1],
            pebble_of_chunk[strip_starts[s]],
        );
        let p_previous = pebble_of_chunk[strip_starts[s - 1]];
        let (reach_before, reach_before_previous) =
            (reach[p0] as usize, reach[p_previous] as usize);
        // Head: reach_before_previous < first pebble <= reach_before (ascending in c).
        let head_start = chunks.start
            + pebble_of_chunk[chunks.clone()].partition_point(|&pa| pa <= reach_before_previous);
        let head_end = chunks.start
            + pebble_of_chunk[chunks.clone()].partition_point(|&pa| pa <= reach_before);
        if head_start >= head_end {
            continue;
        }
        let pebbles = pebble_of_chunk[head_start]..pebble_of_chunk[head_end];
        // The previous strip's first row whose partners may reach the head, and its chunk.
        let first_row = p_previous
            + reach[p_previous + 1..=p0].partition_point(|&r| (r as usize) < pebbles.start);
        let previous = strip_starts[s - 1]..chunks.start;
        let tail_start = previous.start
            + pebble_of_chunk[previous.clone()].partition_point(|&pa| pa <= first_row)
            - 1;
        plans[s].head = head_start..head_end;
        plans[s - 1].tail = tail_start.max(previous.start)..previous.end;
        plans[s - 1].next_head_pebbles = pebbles;
    }
    plans
}

/// What one strip hands the next in a step: the force and moment of each of its slots that a
/// head pebble of the next strip has below that strip's first slot, in the order of the lower
/// incidence.
#[derive(Default)]
struct Handoff {
    state: std::sync::Mutex<Handed>,
    changed: std::sync::Condvar,
    /// Set with the state (for a wait that spins before it sleeps).
    settled: std::sync::atomic::AtomicBool,
}

#[derive(Default)]
enum Handed {
    #[default]
    Waiting,
    Ready(Vec<HandedSlot>),
    /// The strip that was to hand over stopped (panicked) first.
    Abandoned,
}

impl Handoff {
    fn settle(&self, to: Handed) {
        *self
            .state
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner) = to;
        self.settled.store(true, Ordering::Release);
        self.changed.notify_all();
    }

    /// Waits (awake at first) for the hand-over; `None` if the other strip stopped first.
    fn take(&self) -> Option<Vec<HandedSlot>> {
        wait_awake(|| self.settled.load(Ordering::Acquire), WAIT_FOR_STRIPS);
        let mut state = self
            .state
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        while matches!(*state, Handed::Waiting) {
            state = self
                .changed
                .wait(state)
                .unwrap_or_else(std::sync::PoisonError::into_inner);
        }
        match std::mem::replace(&mut *state, Handed::Abandoned) {
            Handed::Ready(slots) => Some(slots),
            _ => None,
        }
    }
}

/// Abandons a hand-over that was not made when dropped (a strip that panics), so that the
/// strip waiting for it stops waiting.
struct HandOver<'h>(Option<&'h Handoff>);

impl HandOver<'_> {
    fn give(&mut self, slots: Vec<HandedSlot>) {
        if let Some(h) = self.0.take() {
            h.settle(Handed::Ready(slots));
        }
    }
}

impl Drop for HandOver<'_> {
    fn drop(&mut self) {
        if let Some(h) = self.0.take() {
            h.settle(Handed::Abandoned);
        }
    }
}

/// One strip: the forces of its tail chunks first (handed to the next strip at once), then
/// forces and bodies chunk by chunk, except for its head chunks (their bodies at the end, with
/// what the previous strip handed over) and the chunks left for the second pass (a row before
/// the previous strip may refer to them, or the strips do not trade).
fn run_strip(
    forces: &ForceStage,
    bodies: &BodyStage,
    mut st: Strip,
    pebble_of_chunk: &[usize],
    n_bodies: usize,
    energy: bool,
) -> StripResult {
    // Made before any work, so that a panic in it abandons the hand-over.
    let mut hand_over = HandOver(st.publish.take());
    let first_chunk = st.chunks.start;
    let p0 = pebble_of_chunk[first_chunk];
    let b0 = first_chunk * BODY_CHUNK;
    let s0 = forces.pair_start()[p0] as usize;
    let mut done = Vec::with_capacity(st.chunks.len());
    let mut left = Vec::new();
    let mut contact_energy = vec![PebbleAccum::default(); if energy { st.chunks.len() } else { 0 }];
    // The energy terms of a chunk's pebbles, summed in pebble order as soon as its forces are done.
    let most_pebbles = st
        .chunks
        .clone()
        .map(|c| pebble_of_chunk[c + 1] - pebble_of_chunk[c])
        .max()
        .unwrap_or(0);
    let mut accum = vec![PebbleAccum::default(); if energy { most_pebbles } else { 0 }];
    let mut chunk_forces = |st: &mut Strip, c: usize| {
        let e = strip_chunk_forces(forces, st, c, pebble_of_chunk, &mut accum, energy);
        if energy {
            contact_energy[c - first_chunk] = e;
        }
    };
    for c in st.plan.tail.clone() {
        chunk_forces(&mut st, c);
    }
    if !st.plan.tail.is_empty() {
        // The next strip's head pebbles' lower slots in this strip, in lower-incidence order.
        let (lower_start, lower_slot) = (bodies.lower_start, bodies.lower_slot);
        let next_first_slot = forces.pair_start()[pebble_of_chunk[st.chunks.end]] as usize;
        let entries = lower_start[st.plan.next_head_pebbles.start] as usize
            ..lower_start[st.plan.next_head_pebbles.end] as usize;
        let handed: Vec<HandedSlot> = lower_slot[entries]
            .iter()
            .filter(|&&slot| (slot as usize) < next_first_slot)
            .map(|&slot| HandedSlot::of(&st.pair_slots[slot as usize - s0]))
            .collect();
        hand_over.give(handed);
    }
    let referred_to_earlier = |pa: usize, pb: usize| {
        // Whether a slot of an earlier strip may refer to the chunk's pebbles (never so in the
        // first strip): whether a row before the strip reaches the chunk (may say so of a chunk
        // that its rows jump over: that chunk waits for the second pass for nothing, with the
        // same result). Without `reach`, exactly, from each pebble's lowest lower slot.
        s0 > 0
            && match bodies.reach.get(p0) {
                Some(&reach) => reach as usize >= pa,
                None => {
                    let (lower_start, lower_slot) = (bodies.lower_start, bodies.lower_slot);
                    (pa..pb).any(|q| {
                        lower_start[q] < lower_start[q + 1]
                            && (lower_slot[lower_start[q] as usize] as usize) < s0
                    })
                }
            }
    };
    for c in st.chunks.clone() {
        if !st.plan.tail.contains(&c) {
            chunk_forces(&mut st, c);
        }
        if st.plan.head.contains(&c) {
            continue;
        }
        if referred_to_earlier(pebble_of_chunk[c], pebble_of_chunk[c + 1]) {
            left.push(c);
            continue;
        }
        let e = strip_chunk_bodies(bodies, &mut st, c, pebble_of_chunk, (b0, s0), n_bodies, &[]);
        done.push((c, e.0));
    }
    if let Some(handoff) = st.receive {
        let Some(handed) = handoff.take() else {
            // The previous strip stopped (its panic reaches the caller): nothing more to do.
            return StripResult {
                done,
                left,
                contact_energy,
            };
        };
        let mut from = 0;
        for c in st.plan.head.clone() {
            let handed = &handed[from..];
            let (e, taken) = strip_chunk_bodies(
                bodies,
                &mut st,
                c,
                pebble_of_chunk,
                (b0, s0),
                n_bodies,
                handed,
            );
            from += taken;
            done.push((c, e));
        }
        debug_assert_eq!(from, handed.len(), "every handed slot taken");
    }
    StripResult {
        done,
        left,
        contact_energy,
    }
}

/// The force stage of chunk `c` of the strip; its contact energy terms (zero without `energy`).
fn strip_chunk_forces(
    forces: &ForceStage,
    st: &mut Strip,
    c: usize,
    pebble_of_chunk: &[usize],
    accum: &mut [PebbleAccum],
    energy: bool,
) -> PebbleAccum {
    let (pair_start, wall_start) = (forces.pair_start(), forces.wall_start());
    let p0 = pebble_of_chunk[st.chunks.start];
    let (s0, w0) = (pair_start[p0] as usize, wall_start[p0] as usize);
    let (pa, pb) = (pebble_of_chunk[c], pebble_of_chunk[c + 1]);
    let rows = pair_start[pa] as usize - s0..pair_start[pb] as usize - s0;
    let walls = wall_start[pa] as usize - w0..wall_start[pb] as usize - w0;
    let pebbles = pa - p0..pb - p0;
    let acc = if energy {
        let acc = &mut accum[..pebbles.len()];
        acc.fill(PebbleAccum::default());
        acc
    } else {
        &mut []
    };
    forces.chunk(
        pa,
        ChunkRows {
            force: &mut st.pebble_force[pebbles.clone()],
            torque: &mut st.pebble_torque[pebbles.clone()],
            pair_slots: &mut st.pair_slots[rows.clone()],
            wall_slots: &mut st.wall_slots[walls],
            deferred: if energy {
                &mut st.deferred[rows]
            } else {
                &mut []
            },
            acc,
        },
    );
    if energy {
        accum[..pebbles.len()]
            .iter()
            .fold(PebbleAccum::default(), |a, &e| a + e)
    } else {
        PebbleAccum::default()
    }
}

/// The body stage of chunk `c` of the strip (`b0`: the strip's first body, `s0` its first
/// slot), with the lower slots before the strip from `handed`; its energy terms and how many
/// of `handed` it took.
#[allow(clippy::too_many_arguments)]
fn strip_chunk_bodies(
    bodies: &BodyStage,
    st: &mut Strip,
    c: usize,
    pebble_of_chunk: &[usize],
    (b0, s0): (usize, usize),
    n_bodies: usize,
    handed: &[HandedSlot],
) -> (BodyEnergy, usize) {
    let p0 = pebble_of_chunk[st.chunks.start];
    let pebbles = pebble_of_chunk[c] - p0..pebble_of_chunk[c + 1] - p0;
    let body_range = c * BODY_CHUNK - b0..((c + 1) * BODY_CHUNK).min(n_bodies) - b0;
    let chunk = BodyChunk {
        first_body: c * BODY_CHUNK,
        pos: &mut st.pos[body_range.clone()],
        angle: &mut st.angle[body_range.clone()],
        vel: &mut st.vel[body_range.clone()],
        omega: &mut st.omega[body_range.clone()],
        force: &mut st.force[body_range.clone()],
        torque: &mut st.torque[body_range],
        pebble_force: &mut st.pebble_force[pebbles.clone()],
        pebble_torque: &mut st.pebble_torque[pebbles.clone()],
        next_pos: &mut st.next_pos[pebbles.clone()],
        next_vel: &mut st.next_vel[pebbles.clone()],
        next_omega: &mut st.next_omega[pebbles],
    };
    bodies.chunk(chunk, st.pair_slots, s0, handed)
}

#[cfg(test)]
mod tests {
    use super::{balanced_strips, plan_trades, run_strips_on_own_threads};
    use super::{HandOver, Handoff, StripPlan};

    /// The trades on a list whose rows reach 300 pebbles ahead (chunks of 256): a strip's head
    /// is the chunks its previous strip's rows reach, its tail the chunks whose rows reach the
    /// next strip's head; a chunk also reached from two strips back is no head (second pass).
    #[test]
    fn strips_trade_the_rows_that_reach_across() {
        let n = 10 * 256;
        let pebble_of_chunk: Vec<usize> = (0..=10).map(|c| 256 * c).collect();
        // reach[p]: the largest partner of the rows before p (row i reaches i + 300).
        let reach: Vec<u32> = (0..=n)
            .map(|p| {
                if p == 0 {
                    0
                } else {
                    (p - 1 + 300).min(n - 1) as u32
                }
            })
            .collect();
        let plans = plan_trades(&[0, 5, 10], &pebble_of_chunk, &reach);
        // Strip 1 starts at pebble 1280; rows before it reach 1579: chunks 5 and 6 (1280, 1536).
        assert_eq!(plans[1].head, 5..7);
        // The first row reaching 1280 is 980, in chunk 3: strip 0's tail is chunks 3 and 4.
        assert_eq!(plans[0].tail, 3..5);
        assert_eq!(plans[0].next_head_pebbles, 1280..1792);
        assert_eq!((plans[1].tail.clone(), plans[0].head.clone()), (0..0, 0..0));
        // One chunk per strip: chunk 2 is reached from strip 0 (two back): no head for strip 2;
        // chunk 1 is strip 1's head, handed over by strip 0 (its only chunk, all of it tail).
        let plans = plan_trades(&[0, 1, 2, 3], &pebble_of_chunk[..=3], &reach[..=768]);
        assert_eq!(plans[1].head, 1..2);
        assert_eq!(plans[0].tail, 0..1);
        assert_eq!(plans[2], StripPlan::default());
        assert_eq!(plans[1].tail, 0..0);
    }

    /// A strip that stops before it hands over (a panic) abandons the hand-over: the strip
    /// waiting for it gets `None` instead of waiting forever; one that hands over is taken.
    #[test]
    fn an_abandoned_hand_over_ends_the_wait() {
        let handoff = Handoff::default();
        std::thread::scope(|s| {
            s.spawn(|| {
                let _unmade = HandOver(Some(&handoff));
                std::thread::sleep(std::time::Duration::from_millis(20));
            });
            assert!(handoff.take().is_none());
        });
        let handoff = Handoff::default();
        std::thread::scope(|s| {
            s.spawn(|| HandOver(Some(&handoff)).give(vec![Default::default(); 3]));
            assert_eq!(handoff.take().map(|v| v.len()), Some(3));
        });
    }

    /// The strips cover the chunks in order, each at least one, and none has more work than an
    /// even share plus one chunk's; an even load gets the even cut.
    #[test]
    fn strips_are_balanced_by_work() {
        // 12 chunks of 10 pebbles: the first 6 with 50 pair slots each (work 60), the rest with
        // none (work 10), but one wall slot per pebble in the last (work 20).
        let pebble_of_chunk: Vec<usize> = (0..=12).map(|c| 10 * c).collect();
        let mut pair_start = vec![0u32];
        let mut wall_start = vec![0u32];
        for q in 0..120 {
            pair_start.push(pair_start[q] + if q < 60 { 5 } else { 0 });
            wall_start.push(wall_start[q] + u32::from(q >= 110));
        }
        let work = |c: usize| {
            let (a, b) = (pebble_of_chunk[c], pebble_of_chunk[c + 1]);
            (b - a)
                + (pair_start[b] - pair_start[a]) as usize
                + (wall_start[b] - wall_start[a]) as usize
        };
        let total: usize = (0..12).map(work).sum();
        let largest = (0..12).map(work).max().unwrap();
        for n_strips in 1..=12 {
            let starts = balanced_strips(&pebble_of_chunk, &pair_start, &wall_start, n_strips);
            assert_eq!(starts.len(), n_strips + 1);
            assert_eq!((starts[0], starts[n_strips]), (0, 12));
            for s in 0..n_strips {
                assert!(starts[s] < starts[s + 1], "{n_strips} strips: {starts:?}");
                let strip: usize = (starts[s]..starts[s + 1]).map(work).sum();
                assert!(
                    strip <= total / n_strips + largest,
                    "{n_strips} strips: {starts:?}"
                );
            }
        }
        // Two strips: cut where the work halves (215 of 430: after 4 chunks, 240), not at 6.
        assert_eq!(
            balanced_strips(&pebble_of_chunk, &pair_start, &wall_start, 2)[1],
            4
        );
        let even: Vec<u32> = (0..=120).map(|q| 3 * q).collect();
        let none = vec![0u32; 121];
        assert_eq!(
            balanced_strips(&pebble_of_chunk, &even, &none, 3),
            vec![0, 4, 8, 12]
        );
    }

    /// Strip s runs on thread s of the pool, every step the same (the point of the function: a
    /// strip's data stays in one core's cache), and the results come back in strip order.
    #[test]
    fn each_strip_runs_on_its_own_thread() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        for _ in 0..20 {
            let ran = pool.install(|| {
                run_strips_on_own_threads(vec![10, 11, 12], |s| (s, rayon::current_thread_index()))
            });
            assert_eq!(ran, vec![(10, Some(0)), (11, Some(1)), (12, Some(2))]);
        }
        // Not one strip per thread: any thread, still in strip order.
        let ran = pool.install(|| run_strips_on_own_threads(vec![1, 2], |s| s * 2));
        assert_eq!(ran, vec![2, 4]);
    }

    /// A strip that panics: the panic reaches the caller at once (the other strip does not wait
    /// for it: it counts as finished) and the pool works afterwards.
    #[test]
    fn a_panicking_strip_reaches_the_caller() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let start = std::time::Instant::now();
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            pool.install(|| {
                run_strips_on_own_threads(vec![0, 1], |s| {
                    assert!(s == 0, "strip {s} fails");
                    s
                })
            })
        }));
        assert!(outcome.is_err());
        assert!(start.elapsed() < std::time::Duration::from_secs(1));
        // The pool still works afterwards.
        let ran = pool.install(|| run_strips_on_own_threads(vec![5, 6], |s| s + 1));
        assert_eq!(ran, vec![6, 7]);
    }
}
