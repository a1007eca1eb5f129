//! The force pass: pair contacts by slab tasks in two interleaved phases, then wall
//! contacts per element.

use crate::contact::{pair_input, resolve, ContactHistory, ContactInput, ContactModel, ContactOutput, PairSide};
use crate::material::{PairParams, PairTable};
use crate::neighbours::NeighbourList;
use crate::particles::Wrench;
use crate::sim::{farther, integrate};
use crate::walls::WallShape;
use glam::DVec3;
use rayon::prelude::*;
use std::sync::Mutex;

/// Read-only element data a force task needs.
///
/// The half-step velocities v_{n+½}, ω_{n+½} are not here: each task reads them through its
/// window ([`Window`]), since its second-phase task also kicks them to v_{n+1}.
pub(crate) struct ElementView<'a> {
    /// Positions at the last neighbour build (for the next step's rebuild decision, made
    /// by the kick; see [`kick_part`]). The positions themselves are read through each
    /// task's window, since a first-phase task may drift them ([`contact_forces`]).
    pub ref_pos: &'a [DVec3],
    pub dt: f64,
    /// Stored predicted velocities: read for fibre elements, and for every element when
    /// `stored` (the forces of `prepare`, before any step has predicted them).
    pub vel_pred: &'a [DVec3],
    pub omega_pred: &'a [DVec3],
    /// The fibres' predicted angular velocities (a fibre element's is its fibre's; not
    /// copied to the elements).
    pub fibre_omega_pred: &'a [DVec3],
    pub stored: bool,
    /// a_n of each element (the wrench `advance` integrated with), for recomputing a free
    /// sphere's predicted velocity.
    pub wrench_prev: &'a [Wrench],
    pub inv_mass: &'a [f64],
    pub body: &'a [u32],
    pub movable: &'a [bool],
    pub g: DVec3,
    pub half: f64,
    pub radius: &'a [f64],
    pub mass: &'a [f64],
    pub inv_inertia: &'a [f64],
    pub material: &'a [u16],
}

impl ElementView<'_> {
    /// Velocity and angular velocity predicted to the end of the step, v_{n+½} + ½Δt a_n:
    /// for a free sphere recomputed with `advance`'s arithmetic (the same bits it used to
    /// store), zero for a fixed or frozen one, stored for a fibre element.
    #[inline(always)]
    fn pred(&self, win: &Window, i: usize) -> (DVec3, DVec3) {
        self.pred_from(i, win.half_step(i))
    }

    /// [`ElementView::pred`] of element i given its half-step velocities (read once for
    /// both uses by [`ElementView::side`]).
    #[inline(always)]
    fn pred_from(&self, i: usize, (v, w): (DVec3, DVec3)) -> (DVec3, DVec3) {
        let b = self.body[i];
        if b != crate::particles::NO_BODY {
            (self.vel_pred[i], self.fibre_omega_pred[b as usize])
        } else if self.stored {
            (self.vel_pred[i], self.omega_pred[i])
        } else if !self.movable[i] {
            (DVec3::ZERO, DVec3::ZERO)
        } else {
            let (dv, dw) = integrate::kick_increment(
                &self.wrench_prev[i],
                self.inv_mass[i],
                self.inv_inertia[i],
                self.g,
                self.half,
            );
            (v + dv, w + dw)
        }
    }

    /// Element k as the pair's input needs it: radius, mass, 1/I, and its velocities
    /// predicted to the end of the step and at the half step.
    #[inline(always)]
    fn side(&self, win: &Window, k: usize) -> PairSide {
        let (vel_half, omega_half) = win.half_step(k);
        let (vel, omega) = self.pred_from(k, (vel_half, omega_half));
        PairSide {
            radius: self.radius[k],
            mass: self.mass[k],
            inv_inertia: self.inv_inertia[k],
            vel,
            omega,
            vel_half,
            omega_half,
        }
    }
}

/// One slab's share of the per-element arrays a task may touch: wrenches (written),
/// positions (drifted by a first-phase task), half-step velocities (read, and kicked by a
/// second-phase task), wrench marks and, with fibres, summed dashpot coefficients. Handed
/// from the slab's first-phase task to its second-phase task.
struct Part<'a> {
    /// Index of the slab's first element.
    base: usize,
    wrench: &'a mut [Wrench],
    pos: &'a mut [DVec3],
    vel: &'a mut [DVec3],
    omega: &'a mut [DVec3],
    /// Set where a task writes a wrench.
    mark: &'a mut [bool],
    /// Empty without fibres.
    damp: &'a mut [f64],
}

impl Part<'_> {
    /// Element j's offset in the part, if it is there.
    #[inline]
    fn offset(&self, j: usize) -> Option<usize> {
        let o = j.wrapping_sub(self.base);
        (o < self.pos.len()).then_some(o)
    }
}

/// The elements one task may touch: its own slab s and the next, s + 1 (slab 0 for the
/// wrapping slab's second-phase task; none for a last slab that pairs with nothing after
/// it).
struct Window<'a> {
    own: Part<'a>,
    next: Option<Part<'a>>,
    /// Every index handed out (so possibly non-zero after the pass).
    touched: Vec<u32>,
}

impl<'a> Window<'a> {
    /// The part that holds element j, and j's offset there.
    #[inline]
    fn locate(&self, j: usize) -> (&Part<'a>, usize) {
        if let Some(o) = self.own.offset(j) {
            return (&self.own, o);
        }
        let next = self.next.as_ref().expect("a pair's elements are in the task's window");
        let o = next.offset(j).expect("a pair's elements are in the task's window");
        (next, o)
    }

    /// [`Window::locate`] for writing.
    #[inline]
    fn locate_mut(&mut self, j: usize) -> (&mut Part<'a>, usize) {
        if let Some(o) = self.own.offset(j) {
            return (&mut self.own, o);
        }
        let next = self.next.as_mut().expect("a pair's elements are in the task's window");
        let o = next.offset(j).expect("a pair's elements are in the task's window");
        (next, o)
    }

    /// Position of element j.
    #[inline]
    fn pos(&self, j: usize) -> DVec3 {
        let (p, o) = self.locate(j);
        p.pos[o]
    }

    /// v_{n+½} and ω_{n+½} of element j.
    #[inline]
    fn half_step(&self, j: usize) -> (DVec3, DVec3) {
        let (p, o) = self.locate(j);
        (p.vel[o], p.omega[o])
    }

    /// True with fibres (the dashpot sums are kept).
    #[inline]
    fn has_damping(&self) -> bool {
        !self.own.damp.is_empty()
    }

    /// Second half kick of the window's free spheres, once every contribution to their
    /// wrenches is in. Returns the largest squared displacement the next step's drift will
    /// give them (see [`kick_part`]).
    fn kick_spheres(&mut self, v: &ElementView) -> f64 {
        let mut worst = 0.0;
        for p in std::iter::once(&mut self.own).chain(self.next.as_mut()) {
            worst = farther(worst, kick_part(v, p.base, p.wrench, p.mark, p.pos, p.vel, p.omega));
        }
        worst
    }

    /// The fused drift: first half kick and drift of the window's free spheres
    /// (`advance`'s arithmetic, see [`drift_part`]), then their wrench marks cleared for
    /// the wrenches this pass sums.
    fn drift_spheres(&mut self, v: &ElementView) -> f64 {
        let mut worst = 0.0;
        for p in std::iter::once(&mut self.own).chain(self.next.as_mut()) {
            worst = farther(worst, drift_part(v, p.base, p.mark, p.pos, p.vel, p.omega));
            p.mark.fill(false);
        }
        worst
    }

    /// Zeroes the window's wrenches.
    fn zero_wrenches(&mut self) {
        for p in std::iter::once(&mut self.own).chain(self.next.as_mut()) {
            p.wrench.fill(Wrench::default());
        }
    }

    /// Adds a contact's dashpot coefficient to element j's sum (j a fibre element).
    #[inline]
    fn add_damping(&mut self, j: usize, c: f64) {
        let (p, o) = self.locate_mut(j);
        p.damp[o] += c;
    }

    #[inline]
    fn get(&mut self, j: usize) -> &mut Wrench {
        self.touched.push(j as u32);
        let (p, o) = self.locate_mut(j);
        p.mark[o] = true;
        &mut p.wrench[o]
    }
}

/// Splits `data` (per element, `per` entries each) at the slab bounds: one slice per slab.
/// An empty array (the dashpot sums without fibres) gives empty slices.
fn split_slabs<'a, T>(data: &'a mut [T], bounds: &[usize], per: usize) -> Vec<&'a mut [T]> {
    let n_slabs = bounds.len() - 1;
    if data.is_empty() {
        return (0..n_slabs).map(|_| <&mut [T]>::default()).collect();
    }
    let mut out = Vec::with_capacity(n_slabs);
    let mut rest = data;
    for s in 0..n_slabs {
        let (h, tail) = std::mem::take(&mut rest).split_at_mut((bounds[s + 1] - bounds[s]) * per);
        out.push(h);
        rest = tail;
    }
    out
}

/// Constant inputs of the force pass.
pub(crate) struct PairPass<'a> {
    pub view: ElementView<'a>,
    pub pairs: &'a PairTable,
    pub model: ContactModel,
    pub dt: f64,
    pub shifts: [DVec3; crate::neighbours::grid::SHIFTS],
    pub walls: &'a [(WallShape, Vec<PairParams>)],
    /// Distance within which a bonded JKR wall contact is still evaluated (m).
    pub margin: f64,
    /// False for fixed elements (they meet no wall).
    pub movable: &'a [bool],
    /// With a fused drift, the largest squared displacement it may give (checked with
    /// debug assertions on).
    pub drift_limit: f64,
}

/// Force on a wall and the power it delivers to the elements, summed over its contacts.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct WallLoad {
    /// Force on the wall (N): minus the sum of the forces on the elements.
    pub force: DVec3,
    /// Power the wall delivers to the elements (W): Σ F·v_surface + M_roll·ω_wall, with F
    /// and M_roll the force and rolling couple on the element.
    pub power: f64,
}

/// What one slab's task of the force pass returns: its wall loads, the element indices
/// whose wrench it wrote, and its largest predicted squared drift.
type SlabResult = (Vec<WallLoad>, Vec<u32>, f64);

/// The per-element and per-wall-contact arrays the force pass reads and writes (see
/// [`contact_forces`] for what each holds on entry and on return).
pub(crate) struct ForceArrays<'a> {
    /// Wrenches, zeroed and summed.
    pub wrench: &'a mut [Wrench],
    /// Positions (drifted here with `drift`).
    pub pos: &'a mut [DVec3],
    /// Half-step velocities (kicked here with `kick`).
    pub vel: &'a mut [DVec3],
    /// Half-step angular velocities (as `vel`).
    pub omega: &'a mut [DVec3],
    /// Marks of the wrenches written.
    pub mark: &'a mut [bool],
    /// Summed dashpot coefficients per element (fibres read them).
    pub damping: &'a mut [f64],
    /// Tangential histories of the wall contacts, element-major.
    pub wall_hist: &'a mut [ContactHistory],
    /// Which element touched a wall this step.
    pub wall_touch: &'a mut [bool],
}

/// How one force pass runs: what it fuses in and on which threads.
pub(crate) struct PassRun<'a> {
    /// Kick the free spheres to the end of the step after their wrenches are complete.
    pub kick: bool,
    /// Do the step's first half kick and drift inside the pass.
    pub drift: bool,
    /// The threads and their slabs.
    pub team: &'a crate::sim::team::Team,
    /// The only indices where `wrench` may hold anything but +0, when known.
    pub nonzero: Option<Vec<u32>>,
}

/// Computes every contact force: zeroes `wrench`, then runs the slab tasks (pairs of the
/// slab's rows, then the walls of the slab's elements). Returns the load on each wall,
/// summed in task order (so independent of the thread count), and the indices of the
/// wrenches written (every other one is +0).
///
/// The task of slab s writes to slabs s and s + 1. Tasks of even slabs (the first phase)
/// share no element with each other, nor do those of odd slabs (the second), and an odd
/// slab's task runs after the two even ones it shares slabs with — so every element gets
/// its first-phase contributions, then its second-phase ones, whatever the schedule. The
/// two phases run as one wavefront (`team::run_wavefront`): a thread runs its even tasks in
/// order and each odd task as soon as both of its even neighbours are done, while their
/// data is still in cache, in one parallel region per step. (As two separate phases, one
/// after the other, the elements were streamed from memory twice per step; at 320 000
/// elements the cost per element-step was 1.34–1.37× that at 5 000, with the wavefront
/// 1.22.)
///
/// `vel`, `omega`: the half-step velocities the laws read. With `kick`, every free sphere's
/// are then kicked to the end of the step, v ← v + ½Δt a_{n+1}: by the second-phase task
/// whose window holds it, as soon as its wrench is complete (the task's data still in
/// cache), and for slab 0 of a list that does not wrap (complete after the first phase)
/// after the pass.
///
/// `mark`: on entry, all false — or, with `drift`, the marks of `wrench_prev`; on return
/// set at every wrench written (the others stay +0).
///
/// `drift`: the step's first half kick and drift of the free spheres are done here rather
/// than by a pass of their own: each first-phase task drifts its own range (its slabs s and
/// s + 1; together they cover every element once) before it reads any of it, so the
/// elements are streamed from memory once for both. The caller must know that the drift
/// needs no neighbour rebuild (the kick's prediction, see [`kick_part`]).
///
/// `nonzero`: when known, the only indices at which `wrench` may hold anything but +0
/// (they alone are zeroed); `None` zeroes it all.
///
/// Returns also, with `kick`, the largest squared displacement from the build positions
/// that the next step's drift will give the free spheres (0 without `kick`).
pub(crate) fn contact_forces(
    pass: &PairPass,
    nl: &mut NeighbourList,
    arrays: ForceArrays<'_>,
    run: PassRun<'_>,
) -> SlabResult {
    let ForceArrays {
        wrench,
        pos,
        vel,
        omega,
        mark,
        damping,
        wall_hist,
        wall_touch,
    } = arrays;
    let PassRun {
        kick,
        drift,
        team,
        nonzero,
    } = run;
    let nw = pass.walls.len();
    let mut wall_total = vec![WallLoad::default(); nw];
    let mut written = Vec::new();
    let mut next_worst: f64 = 0.0;
    let n_slabs = nl.slab_bounds.len().saturating_sub(1);
    if n_slabs == 0 {
        // (The caller fuses the drift only into a pass with slabs.)
        wrench.fill(Wrench::default());
        if kick {
            next_worst = kick_range(pass, team.owners() == 1, wrench, mark, pos, vel, omega, 0);
        }
        return (wall_total, written, next_worst);
    }
    let zero_all = match nonzero {
        Some(list) => {
            for k in list {
                wrench[k as usize] = Wrench::default();
            }
            false
        }
        None => true,
    };
    let bounds = nl.slab_bounds.clone();
    let row_start = &nl.row_start;
    let other = &nl.other;
    let shift = &nl.shift;
    let wraps = nl.wraps;
    // What only slab s's own task touches: its rows' histories, its elements' wall
    // histories and flags.
    type Rest<'t> = (&'t mut [ContactHistory], &'t mut [ContactHistory], &'t mut [bool]);
    let rests: Vec<Mutex<Option<Rest>>> = {
        let row_bounds: Vec<usize> = bounds.iter().map(|&b| row_start[b] as usize).collect();
        let first = row_bounds[0];
        let row_bounds: Vec<usize> = row_bounds.iter().map(|&b| b - first).collect();
        let hist = split_slabs(&mut nl.hist[first..], &row_bounds, 1);
        let wh = split_slabs(wall_hist, &bounds, nw);
        let wt = split_slabs(wall_touch, &bounds, 1);
        hist.into_iter()
            .zip(wh)
            .zip(wt)
            .map(|((h, wh), wt)| Mutex::new(Some((h, wh, wt))))
            .collect()
    };
    // What the first-phase task of a slab hands on to its second-phase task.
    let parts = slab_parts(
        &bounds,
        SlabArrays {
            wrench,
            pos,
            vel,
            omega,
            mark,
            damping,
        },
    );
    let sched = Schedule { n_slabs, wraps };
    let (next_of, deps) = (|s| sched.next_of(s), |s| sched.deps(s));
    let take_part = |x: usize| -> Part {
        parts[x]
            .lock()
            .ok()
            .and_then(|mut p| p.take())
            .expect("a slab's part is free once the tasks before it are done")
    };
    let put_part = |x: usize, part| {
        if let Ok(mut slot) = parts[x].lock() {
            *slot = Some(part);
        }
    };
    let orders = sched.task_orders(&team.slabs);
    let results = crate::sim::team::run_wavefront(&orders, n_slabs, deps, |s| {
        let phase = s % 2;
        let next = next_of(s);
        let mut win = Window {
            own: take_part(s),
            next: next.map(take_part),
            touched: Vec::new(),
        };
        let (hist, wh, wt) = rests[s]
            .lock()
            .ok()
            .and_then(|mut r| r.take())
            .expect("each slab's own data goes to its task once");
        if phase == 0 && drift {
            let worst = win.drift_spheres(&pass.view);
            debug_assert!(worst <= pass.drift_limit, "the kick's prediction allowed this drift");
        }
        if phase == 0 && zero_all {
            // The first-phase windows (slabs s and s + 1 for even s) cover every element
            // once: zero the wrenches here, just before they are summed into.
            win.zero_wrenches();
        }
        let first = row_start[bounds[s]] as usize;
        let mut on_walls = vec![WallLoad::default(); nw];
        for i in bounds[s]..bounds[s + 1] {
            let (a, b) = (row_start[i] as usize, row_start[i + 1] as usize);
            if a != b {
                slab_rows(
                    pass,
                    i,
                    &other[a..b],
                    &shift[a..b],
                    &mut hist[a - first..b - first],
                    &mut win,
                );
            }
            if nw > 0 && pass.movable[i] {
                let k = i - bounds[s];
                // Most elements are out of every wall's reach with no wall history to
                // reset: for them `element_walls` would do nothing, and its set-up is
                // skipped.
                let (p, r) = (win.pos(i), pass.view.radius[i]);
                if wt[k]
                    || pass
                        .walls
                        .iter()
                        .any(|(shape, _)| shape.contact(p, r, pass.margin).is_some())
                {
                    wt[k] = element_walls(pass, i, &mut wh[k * nw..(k + 1) * nw], wt[k], &mut win, &mut on_walls);
                }
            }
        }
        let mut worst = 0.0;
        if phase == 1 && kick {
            // Every contribution to this window is in: the first-phase tasks of slabs
            // s − 1 and s + 1 are done, and no other task adds to them.
            worst = win.kick_spheres(&pass.view);
        }
        let Window {
            own,
            next: next_part,
            touched,
        } = win;
        put_part(s, own);
        if let (Some(x), Some(part)) = (next, next_part) {
            put_part(x, part);
        }
        (on_walls, touched, worst)
    });
    sum_slab_results(results, &mut wall_total, &mut written, &mut next_worst);
    if kick && !wraps {
        // Slab 0 is in no second-phase window; its wrenches were complete after the first.
        let p = take_part(0);
        next_worst = farther(
            next_worst,
            kick_part(&pass.view, 0, p.wrench, p.mark, p.pos, p.vel, p.omega),
        );
    }
    (wall_total, written, next_worst)
}

/// The arrays a pass hands out to its slab tasks, slab by slab.
struct SlabArrays<'a> {
    wrench: &'a mut [Wrench],
    pos: &'a mut [DVec3],
    vel: &'a mut [DVec3],
    omega: &'a mut [DVec3],
    mark: &'a mut [bool],
    damping: &'a mut [f64],
}

/// Each slab's [`Part`] (what its first-phase task hands on to its second-phase task),
/// split at `bounds`.
fn slab_parts<'a>(bounds: &[usize], arrays: SlabArrays<'a>) -> Vec<Mutex<Option<Part<'a>>>> {
    let n_slabs = bounds.len().saturating_sub(1);
    let mut wrench = split_slabs(arrays.wrench, bounds, 1).into_iter();
    let mut pos = split_slabs(arrays.pos, bounds, 1).into_iter();
    let mut vel = split_slabs(arrays.vel, bounds, 1).into_iter();
    let mut omega = split_slabs(arrays.omega, bounds, 1).into_iter();
    let mut mark = split_slabs(arrays.mark, bounds, 1).into_iter();
    let mut damp = split_slabs(arrays.damping, bounds, 1).into_iter();
    (0..n_slabs)
        .map(|s| {
            let mut take = || -> Option<Part> {
                Some(Part {
                    base: bounds[s],
                    wrench: wrench.next()?,
                    pos: pos.next()?,
                    vel: vel.next()?,
                    omega: omega.next()?,
                    mark: mark.next()?,
                    damp: damp.next()?,
                })
            };
            Mutex::new(take())
        })
        .collect()
}

/// The two-phase order of a pass's slab tasks: slab s's task works on slabs s and
/// `next_of(s)`; the tasks of even slabs (the first phase) run before those of odd slabs
/// (the second) that share a slab with them.
#[derive(Clone, Copy)]
struct Schedule {
    n_slabs: usize,
    wraps: bool,
}

impl Schedule {
    /// The slab that slab s's task shares with the next task.
    fn next_of(&self, s: usize) -> Option<usize> {
        if s + 1 < self.n_slabs {
            Some(s + 1)
        } else if self.wraps && s % 2 == 1 {
            Some(0)
        } else {
            None
        }
    }

    /// The first-phase task covering slab x.
    fn first_of(x: usize) -> usize {
        x - x % 2
    }

    /// The first-phase tasks that slab s's task waits for.
    fn deps(&self, s: usize) -> [Option<usize>; 2] {
        if s.is_multiple_of(2) {
            [None, None]
        } else {
            [Some(Self::first_of(s)), self.next_of(s).map(Self::first_of)]
        }
    }

    /// Each owner's tasks, from the team's slab ranges (one owner of all when they do not
    /// describe these slabs: the team is made at every build, so only a caller that skipped
    /// one could see that): its slabs' first-phase tasks in order, each second-phase task
    /// right after the later of its two first-phase tasks (its data still in cache), and at
    /// the end those that wait for another thread's slabs.
    fn task_orders(&self, team_slabs: &[usize]) -> Vec<Vec<usize>> {
        let n_slabs = self.n_slabs;
        let whole = [0, n_slabs];
        let ranges: &[usize] = match team_slabs {
            r if r.len() >= 2 && r.first() == Some(&0) && r.last() == Some(&n_slabs) => r,
            _ => &whole,
        };
        ranges
            .windows(2)
            .map(|w| {
                let (a, b) = (w[0], w[1]);
                let inside = |d: Option<usize>| d.is_none_or(|d| (a..b).contains(&d));
                let mut order = Vec::with_capacity(b - a);
                let mut tail = Vec::new();
                for s in a..b {
                    if s % 2 == 0 {
                        order.push(s);
                    }
                    // The second-phase task of slab s − 1 once its first-phase tasks (s − 2
                    // and s) are listed.
                    if s % 2 == 0 && s > a {
                        let p = s - 1;
                        if self.deps(p).iter().all(|&d| inside(d)) && self.next_of(p) == Some(s) {
                            order.push(p);
                        } else {
                            tail.push(p);
                        }
                    }
                }
                if b > a && (b - 1) % 2 == 1 {
                    tail.push(b - 1);
                }
                order.extend(tail);
                order
            })
            .collect()
    }
}

/// The slab tasks' wall loads, touched wrenches and next-drift bounds, summed in the order
/// of the two phases (even slabs, then odd), as they ran before the wavefront: the wall
/// loads' bits do not depend on the schedule.
fn sum_slab_results(
    results: Vec<SlabResult>,
    wall_total: &mut [WallLoad],
    written: &mut Vec<u32>,
    next_worst: &mut f64,
) {
    let n_slabs = results.len();
    let mut results: Vec<Option<SlabResult>> = results.into_iter().map(Some).collect();
    for phase in 0..2 {
        for s in (phase..n_slabs).step_by(2) {
            let Some((part, touched, worst)) = results[s].take() else {
                continue;
            };
            *next_worst = farther(*next_worst, worst);
            written.extend_from_slice(&touched);
            for (t, p) in wall_total.iter_mut().zip(part) {
                t.force += p.force;
                t.power += p.power;
            }
        }
    }
}

/// Second half kick, v ← v + ½Δt a_{n+1}, of the free spheres among elements
/// `first..first + vel.len()`. An unmarked wrench is +0 and is not read: the gravity
/// increment it gives, (+0·(1/m) + g)·½Δt, is used instead (and +0 is still added to ω, so
/// that −0 becomes +0 as the full update would make it).
///
/// The next step's first half kick adds the same increment again and drifts, x + Δt (v +
/// ½Δt a_{n+1}): with the same arithmetic, the displacement it will give is known here.
/// Returns the largest squared displacement from the build positions that drift will
/// give, so that the next step knows before drifting whether it must rebuild the lists.
#[inline]
fn kick_part(
    v: &ElementView,
    first: usize,
    wrench: &[Wrench],
    mark: &[bool],
    pos: &[DVec3],
    vel: &mut [DVec3],
    omega: &mut [DVec3],
) -> f64 {
    let dv0 = integrate::gravity_increment(v.g, v.half);
    let len = vel.len();
    let r = first..first + len;
    let (body, movable) = (&v.body[r.clone()], &v.movable[r.clone()]);
    let (inv_mass, inv_inertia, ref_pos) = (&v.inv_mass[r.clone()], &v.inv_inertia[r.clone()], &v.ref_pos[r]);
    let (wrench, mark, omega, pos) = (&wrench[..len], &mark[..len], &mut omega[..len], &pos[..len]);
    let mut worst: f64 = 0.0;
    for k in 0..len {
        if body[k] == crate::particles::NO_BODY && movable[k] {
            let dv = if mark[k] {
                let (dv, dw) = integrate::kick_increment(&wrench[k], inv_mass[k], inv_inertia[k], v.g, v.half);
                omega[k] += dw;
                dv
            } else {
                omega[k] += DVec3::ZERO;
                dv0
            };
            let v1 = vel[k] + dv;
            vel[k] = v1;
            // The next step's first half kick adds the same increment, then drifts.
            let next = integrate::drift(pos[k], v1 + dv, v.dt);
            worst = farther(worst, next.distance_squared(ref_pos[k]));
        }
    }
    worst
}

/// First half kick and drift of the free spheres among elements `first..first +
/// pos.len()`, v ← v + ½Δt a_n, x ← x + Δt v, with a_n from `wrench_prev` and `mark` its
/// marks (`advance`'s arithmetic, so the same bits). Returns the largest squared
/// displacement from the build positions when debug assertions are on (to check the
/// kick's prediction), else 0.
#[inline]
fn drift_part(
    v: &ElementView,
    first: usize,
    mark: &[bool],
    pos: &mut [DVec3],
    vel: &mut [DVec3],
    omega: &mut [DVec3],
) -> f64 {
    let dv0 = integrate::gravity_increment(v.g, v.half);
    let len = pos.len();
    let r = first..first + len;
    let (body, movable, wrench) = (&v.body[r.clone()], &v.movable[r.clone()], &v.wrench_prev[r.clone()]);
    let (inv_mass, inv_inertia, ref_pos) = (&v.inv_mass[r.clone()], &v.inv_inertia[r.clone()], &v.ref_pos[r]);
    let (mark, vel, omega) = (&mark[..len], &mut vel[..len], &mut omega[..len]);
    let mut worst: f64 = 0.0;
    for k in 0..len {
        if body[k] != crate::particles::NO_BODY || !movable[k] {
            continue;
        }
        let (dv, dw) = if mark[k] {
            integrate::kick_increment(&wrench[k], inv_mass[k], inv_inertia[k], v.g, v.half)
        } else {
            (dv0, DVec3::ZERO)
        };
        let w = vel[k] + dv;
        omega[k] += dw;
        let p = integrate::drift(pos[k], w, v.dt);
        vel[k] = w;
        pos[k] = p;
        if cfg!(debug_assertions) {
            worst = farther(worst, p.distance_squared(ref_pos[k]));
        }
    }
    worst
}

/// [`kick_part`] for elements `first..first + vel.len()`, in parallel chunks.
/// Returns the largest squared displacement of the next drift (see [`kick_part`]).
#[allow(clippy::too_many_arguments)]
fn kick_range(
    pass: &PairPass,
    serial: bool,
    wrench: &[Wrench],
    mark: &[bool],
    pos: &[DVec3],
    vel: &mut [DVec3],
    omega: &mut [DVec3],
    first: usize,
) -> f64 {
    const CHUNK: usize = 1024;
    vel.par_chunks_mut(CHUNK)
        .zip(omega.par_chunks_mut(CHUNK))
        .zip(wrench.par_chunks(CHUNK).zip(mark.par_chunks(CHUNK)))
        .zip(pos.par_chunks(CHUNK))
        .enumerate()
        .with_min_len(if serial { usize::MAX } else { 1 })
        .map(|(c, (((vel, omega), (wrench, mark)), pos))| {
            kick_part(&pass.view, first + c * CHUNK, wrench, mark, pos, vel, omega)
        })
        .reduce(|| 0.0, f64::max)
}

/// The law of the pair (i, j) in contact range — j's centre at `d` from i's, |d|² =
/// `dist2` > 0 — with its history: the output and the torques on i and j, or `None` when
/// it gives no force. Out of line, so that the list loop, where most entries are not in
/// contact, stays small; the sides' state and the laws are inlined here.
#[inline(never)]
fn pair_contact(
    pass: &PairPass,
    win: &Window,
    i: usize,
    j: usize,
    d: DVec3,
    dist2: f64,
    h: &mut ContactHistory,
) -> Option<(ContactOutput, DVec3, DVec3)> {
    let v = &pass.view;
    let (side_i, side_j) = (v.side(win, i), v.side(win, j));
    let (input, li, lj) = pair_input(&side_i, &side_j, d, dist2.sqrt());
    let n = input.normal;
    let params: &PairParams = pass.pairs.get(v.material[i], v.material[j]);
    let out = resolve(&input, params, pass.model, pass.dt, h)?;
    let t_i = (n * li).cross(out.tangential) + out.rolling_torque;
    let t_j = (n * lj).cross(out.tangential) - out.rolling_torque;
    Some((out, t_i, t_j))
}

#[inline]
fn slab_rows(pass: &PairPass, i: usize, others: &[u32], shifts: &[u8], hist: &mut [ContactHistory], win: &mut Window) {
    if others.is_empty() {
        // Nothing to add: the wrench was zeroed and x + 0 = x for every value it can hold
        // (a sum started at +0 is never −0), so skipping the add leaves the bits unchanged.
        return;
    }
    let v = &pass.view;
    let (pi, ri) = (win.pos(i), v.radius[i]);
    let mut acc = Wrench::default();
    let with_damping = win.has_damping();
    let fibre_i = v.body[i] != crate::particles::NO_BODY;
    let mut acc_damping = 0.0;
    let mut any = false;
    for ((&j, &code), h) in others.iter().zip(shifts).zip(hist.iter_mut()) {
        let j = j as usize;
        let d = win.pos(j) + pass.shifts[code as usize] - pi;
        let dist2 = d.length_squared();
        let rj = v.radius[j];
        let sum_r = ri + rj;
        if dist2 >= sum_r * sum_r && !h.bonded {
            if *h != ContactHistory::default() {
                *h = ContactHistory::default();
            }
            continue;
        }
        if dist2 == 0.0 {
            continue; // coincident centres: no defined normal this step
        }
        if let Some((out, t_i, t_j)) = pair_contact(pass, win, i, j, d, dist2, h) {
            any = true;
            acc.force += out.force;
            acc.torque += t_i;
            let wj = win.get(j);
            wj.force -= out.force;
            wj.torque += t_j;
            if with_damping {
                acc_damping += out.damping;
                if v.body[j] != crate::particles::NO_BODY {
                    win.add_damping(j, out.damping);
                }
            }
        }
    }
    if !any {
        // Nothing to add (see above): the wrench stays unwritten and unmarked.
        return;
    }
    let wi_ = win.get(i);
    wi_.force += acc.force;
    wi_.torque += acc.torque;
    if fibre_i && with_damping {
        win.add_damping(i, acc_damping);
    }
}

/// Adds element i's wall contacts to its wrench and their reactions to `on_walls`.
///
/// `touched` false promises that every wall history of i equals the default: the histories
/// of walls out of reach are then left unread (they need no reset). Returns the flag for
/// the next pass: true when some wall was within reach (its history may now be non-zero);
/// false otherwise, since every history out of reach has been reset or was already default.
#[inline(never)]
fn element_walls(
    pass: &PairPass,
    i: usize,
    hist: &mut [ContactHistory],
    touched: bool,
    win: &mut Window,
    on_walls: &mut [WallLoad],
) -> bool {
    let v = &pass.view;
    let (pi, ri) = (win.pos(i), v.radius[i]);
    let mut near = false;
    for (wall_idx, (shape, params)) in pass.walls.iter().enumerate() {
        let Some(c) = shape.contact(pi, ri, pass.margin) else {
            if touched {
                let h = &mut hist[wall_idx];
                if *h != ContactHistory::default() {
                    *h = ContactHistory::default();
                }
            }
            continue;
        };
        let h = &mut hist[wall_idx];
        let p = &params[v.material[i] as usize];
        if !(pass.model.cohesion && p.work_of_adhesion > 0.0) && c.overlap <= 0.0 {
            // `resolve`'s own first exit without cohesion, taken before the velocities are
            // predicted: the history is reset and there is no force.
            *h = ContactHistory::default();
            continue;
        }
        near = true;
        let li = ri - 0.5 * c.overlap;
        let (vi, wi) = v.pred(win, i);
        let v_rel = vi + wi.cross(c.normal * li) - c.surface_velocity;
        let (vhi, whi) = win.half_step(i);
        let v_rel_half = vhi + whi.cross(c.normal * li) - c.surface_velocity;
        let input = ContactInput {
            normal: c.normal,
            overlap: c.overlap,
            r_eff: ri,
            m_eff: v.mass[i],
            v_rel,
            v_rel_half,
            omega_rel: wi - c.omega,
            inv_inertia_sum: v.inv_inertia[i],
        };
        if let Some(out) = resolve(&input, p, pass.model, pass.dt, h) {
            let w = win.get(i);
            w.force += out.force;
            w.torque += (c.normal * li).cross(out.tangential) + out.rolling_torque;
            if v.body[i] != crate::particles::NO_BODY && win.has_damping() {
                win.add_damping(i, out.damping);
            }
            let load = &mut on_walls[wall_idx];
            load.force -= out.force;
            load.power += out.force.dot(c.surface_velocity) + out.rolling_torque.dot(c.omega);
        }
    }
    near
}
