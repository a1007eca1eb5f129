//! The force pass: pair contacts by slab phases, then wall contacts per element.

use crate::contact::{resolve, ContactHistory, ContactInput, ContactModel};
use crate::material::{effective_mass, PairParams, PairTable};
use crate::neighbours::NeighbourList;
use crate::particles::Wrench;
use crate::sim::farther;
use crate::walls::WallShape;
use glam::DVec3;
use rayon::prelude::*;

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
    #[inline]
    fn pred(&self, win: &Window, i: usize) -> (DVec3, DVec3) {
        let b = self.body[i];
        if b != crate::particles::NO_BODY {
            (self.vel_pred[i], self.fibre_omega_pred[b as usize])
        } else if self.stored {
            (self.vel_pred[i], self.omega_pred[i])
        } else if !self.movable[i] {
            (DVec3::ZERO, DVec3::ZERO)
        } else {
            let wr = &self.wrench_prev[i];
            let dv = (wr.force * self.inv_mass[i] + self.g) * self.half;
            let dw = wr.torque * (self.inv_inertia[i] * self.half);
            let (v, w) = win.half_step(i);
            (v + dv, w + dw)
        }
    }
}

/// The elements one task may touch: its own range plus, for the wrapping slab, slab 0 —
/// their wrenches (written), half-step velocities (read, and kicked by a second-phase task)
/// and, with fibres, summed dashpot coefficients.
struct Window<'a> {
    base: usize,
    main: &'a mut [Wrench],
    wrap: &'a mut [Wrench],
    pos_main: &'a mut [DVec3],
    pos_wrap: &'a mut [DVec3],
    vel_main: &'a mut [DVec3],
    vel_wrap: &'a mut [DVec3],
    omega_main: &'a mut [DVec3],
    omega_wrap: &'a mut [DVec3],
    /// The same ranges of the wrench marks: set where the task writes a wrench.
    mark_main: &'a mut [bool],
    mark_wrap: &'a mut [bool],
    /// The same ranges of the fibre elements' summed dashpot coefficients (empty without
    /// fibres).
    damp_main: &'a mut [f64],
    damp_wrap: &'a mut [f64],
    /// Every index handed out (so possibly non-zero after the pass).
    touched: Vec<u32>,
}

/// Element j's entry of a window: in `main` (the task's own range from `base`) or in
/// `wrap` (slab 0, indexed from 0, for the wrapping slab's task).
#[inline]
fn slot<'s, T>(base: usize, main: &'s mut [T], wrap: &'s mut [T], j: usize) -> &'s mut T {
    if j >= base && j - base < main.len() {
        &mut main[j - base]
    } else {
        &mut wrap[j]
    }
}

/// [`slot`] for reading.
#[inline]
fn read<T: Copy>(base: usize, main: &[T], wrap: &[T], j: usize) -> T {
    if j >= base && j - base < main.len() {
        main[j - base]
    } else {
        wrap[j]
    }
}

/// The windows of one phase's tasks over one per-element array, in task order: for the
/// task of slab s (s = phase, phase + 2, …) its own range, slabs s and s + 1, and for the
/// wrapping slab's task of the second phase also slab 0 (else an empty slice). An empty
/// array (the dashpot sums without fibres) gives empty windows.
fn phase_windows<'a, T>(
    data: &'a mut [T],
    (bounds, phase, wraps): (&[usize], usize, bool),
) -> Vec<(&'a mut [T], &'a mut [T])> {
    let n_slabs = bounds.len() - 1;
    let mut out = Vec::with_capacity(n_slabs / 2 + 1);
    if data.is_empty() {
        let mut s = phase;
        while s < n_slabs {
            out.push((<&mut [T]>::default(), <&mut [T]>::default()));
            s += 2;
        }
        return out;
    }
    let mut rest = data;
    let mut offset = 0;
    let mut wrap_part: &mut [T] = &mut [];
    if phase == 1 && wraps {
        let (w0, tail) = rest.split_at_mut(bounds[1]);
        wrap_part = w0;
        rest = tail;
        offset = bounds[1];
    }
    let mut s = phase;
    while s < n_slabs {
        let (start, end) = (bounds[s], bounds[(s + 2).min(n_slabs)]);
        let (_skip, tail) = std::mem::take(&mut rest).split_at_mut(start - offset);
        let (main, tail) = tail.split_at_mut(end - start);
        rest = tail;
        offset = end;
        let wrap = if wraps && s == n_slabs - 1 {
            std::mem::take(&mut wrap_part)
        } else {
            &mut []
        };
        out.push((main, wrap));
        s += 2;
    }
    out
}

impl Window<'_> {
    /// Position of element j.
    #[inline]
    fn pos(&self, j: usize) -> DVec3 {
        read(self.base, self.pos_main, self.pos_wrap, j)
    }

    /// v_{n+½} and ω_{n+½} of element j.
    #[inline]
    fn half_step(&self, j: usize) -> (DVec3, DVec3) {
        (
            read(self.base, self.vel_main, self.vel_wrap, j),
            read(self.base, self.omega_main, self.omega_wrap, j),
        )
    }

    /// Second half kick of the window's free spheres, once every contribution to their
    /// wrenches is in.
    /// Returns the largest squared displacement the next step's drift will give them
    /// (see [`kick_part`]).
    fn kick_spheres(&mut self, v: &ElementView) -> f64 {
        let main = kick_part(
            v,
            self.base,
            self.main,
            self.mark_main,
            self.pos_main,
            self.vel_main,
            self.omega_main,
        );
        let wrap = kick_part(
            v,
            0,
            self.wrap,
            self.mark_wrap,
            self.pos_wrap,
            self.vel_wrap,
            self.omega_wrap,
        );
        main.max(wrap)
    }

    /// The fused drift: first half kick and drift of the free spheres of the task's own
    /// range (`advance`'s arithmetic, see [`drift_part`]), then their wrench marks cleared
    /// for the wrenches this pass sums.
    fn drift_spheres(&mut self, v: &ElementView) -> f64 {
        let worst = drift_part(
            v,
            self.base,
            self.mark_main,
            self.pos_main,
            self.vel_main,
            self.omega_main,
        );
        self.mark_main.fill(false);
        worst
    }

    /// Adds a contact's dashpot coefficient to element j's sum (j a fibre element).
    #[inline]
    fn add_damping(&mut self, j: usize, c: f64) {
        *slot(self.base, self.damp_main, self.damp_wrap, j) += c;
    }

    #[inline]
    fn get(&mut self, j: usize) -> &mut Wrench {
        self.touched.push(j as u32);
        *slot(self.base, self.mark_main, self.mark_wrap, j) = true;
        slot(self.base, self.main, self.wrap, j)
    }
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

/// Computes every contact force: zeroes `wrench`, then runs the slab tasks (pairs of the
/// slab's rows, then the walls of the slab's elements). Returns the load on each wall,
/// summed in task order (so independent of the thread count), and the indices of the
/// wrenches written (every other one is +0).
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
#[allow(clippy::too_many_arguments)]
pub(crate) fn contact_forces(
    pass: &PairPass,
    nl: &mut NeighbourList,
    wrench: &mut [Wrench],
    pos: &mut [DVec3],
    vel: &mut [DVec3],
    omega: &mut [DVec3],
    mark: &mut [bool],
    kick: bool,
    drift: bool,
    team: &crate::sim::team::Team,
    damping: &mut [f64],
    wall_hist: &mut [ContactHistory],
    wall_touch: &mut [bool],
    nonzero: Option<Vec<u32>>,
) -> (Vec<WallLoad>, Vec<u32>, f64) {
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
    // Split the history into one slice per slab.
    let mut slab_hist: Vec<Option<&mut [ContactHistory]>> = Vec::with_capacity(n_slabs);
    {
        let mut rest = nl.hist.as_mut_slice();
        for s in 0..n_slabs {
            let len = (row_start[bounds[s + 1]] - row_start[bounds[s]]) as usize;
            let (h, tail) = rest.split_at_mut(len);
            slab_hist.push(Some(h));
            rest = tail;
        }
    }
    let mut slab_walls: Vec<Option<&mut [ContactHistory]>> = Vec::with_capacity(n_slabs);
    {
        let mut rest = wall_hist;
        for s in 0..n_slabs {
            let (h, tail) = rest.split_at_mut((bounds[s + 1] - bounds[s]) * nw);
            slab_walls.push(Some(h));
            rest = tail;
        }
    }
    let mut slab_touch: Vec<Option<&mut [bool]>> = Vec::with_capacity(n_slabs);
    {
        let mut rest = wall_touch;
        for s in 0..n_slabs {
            let (h, tail) = rest.split_at_mut(bounds[s + 1] - bounds[s]);
            slab_touch.push(Some(h));
            rest = tail;
        }
    }
    let wraps = nl.wraps;
    for phase in 0..2 {
        type Task<'t> = (
            usize,
            Window<'t>,
            &'t mut [ContactHistory],
            &'t mut [ContactHistory],
            &'t mut [bool],
        );
        let mut tasks: Vec<Task> = Vec::new();
        let layout = (&bounds[..], phase, wraps);
        let mut wrenches = phase_windows(&mut *wrench, layout).into_iter();
        let mut poss = phase_windows(&mut *pos, layout).into_iter();
        let mut vels = phase_windows(&mut *vel, layout).into_iter();
        let mut omegas = phase_windows(&mut *omega, layout).into_iter();
        let mut marks = phase_windows(&mut *mark, layout).into_iter();
        let mut damps = phase_windows(&mut *damping, layout).into_iter();
        let mut s = phase;
        while s < n_slabs {
            let (main, wrap) = wrenches.next().expect("one window per task");
            let (pos_main, pos_wrap) = poss.next().expect("one window per task");
            let (vel_main, vel_wrap) = vels.next().expect("one window per task");
            let (omega_main, omega_wrap) = omegas.next().expect("one window per task");
            let (mark_main, mark_wrap) = marks.next().expect("one window per task");
            let (damp_main, damp_wrap) = damps.next().expect("one window per task");
            if let (Some(h), Some(wh), Some(wt)) = (slab_hist[s].take(), slab_walls[s].take(), slab_touch[s].take()) {
                tasks.push((
                    s,
                    Window {
                        base: bounds[s],
                        main,
                        wrap,
                        pos_main,
                        pos_wrap,
                        vel_main,
                        vel_wrap,
                        omega_main,
                        omega_wrap,
                        mark_main,
                        mark_wrap,
                        damp_main,
                        damp_wrap,
                        touched: Vec::new(),
                    },
                    h,
                    wh,
                    wt,
                ));
            }
            s += 2;
        }
        let task_slabs: Vec<usize> = tasks.iter().map(|t| t.0).collect();
        let queues = team.queues(tasks.len(), |k| task_slabs[k]);
        let on_walls: Vec<(Vec<WallLoad>, Vec<u32>, f64)> =
            crate::sim::team::run_owned(&queues, tasks, |_, (s, mut win, hist, wh, wt)| {
                let first = row_start[bounds[s]] as usize;
                if phase == 0 && drift {
                    let _worst = win.drift_spheres(&pass.view);
                    debug_assert!(_worst <= pass.drift_limit, "the kick's prediction allowed this drift");
                }
                if phase == 0 && zero_all {
                    // The phase-0 windows (slabs s and s + 1 for even s) cover every element
                    // once: zero the wrenches here, just before they are summed into.
                    win.main.fill(Wrench::default());
                }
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
                        // Most elements are out of every wall's reach with no wall history
                        // to reset: for them `element_walls` would do nothing, and its
                        // set-up is skipped.
                        let (p, r) = (win.pos(i), pass.view.radius[i]);
                        if wt[k]
                            || pass
                                .walls
                                .iter()
                                .any(|(shape, _)| shape.contact(p, r, pass.margin).is_some())
                        {
                            wt[k] =
                                element_walls(pass, i, &mut wh[k * nw..(k + 1) * nw], wt[k], &mut win, &mut on_walls);
                        }
                    }
                }
                let mut worst = 0.0;
                if phase == 1 && kick {
                    // Every contribution to this window is in: the first-phase tasks of
                    // slabs s − 1 and s + 1 are done, and no other task adds to them.
                    worst = win.kick_spheres(&pass.view);
                }
                (on_walls, win.touched, worst)
            });
        for (part, touched, worst) in on_walls {
            next_worst = next_worst.max(worst);
            written.extend_from_slice(&touched);
            for (t, p) in wall_total.iter_mut().zip(part) {
                t.force += p.force;
                t.power += p.power;
            }
        }
    }
    if kick && !wraps {
        // Slab 0 is in no second-phase window; its wrenches were complete after the first.
        let end = bounds[1];
        let worst = kick_range(
            pass,
            team.owners() == 1,
            &wrench[..end],
            &mark[..end],
            &pos[..end],
            &mut vel[..end],
            &mut omega[..end],
            0,
        );
        next_worst = next_worst.max(worst);
    }
    (wall_total, written, next_worst)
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
    let dv0 = (DVec3::ZERO + v.g) * v.half;
    let len = vel.len();
    let r = first..first + len;
    let (body, movable) = (&v.body[r.clone()], &v.movable[r.clone()]);
    let (inv_mass, inv_inertia, ref_pos) = (&v.inv_mass[r.clone()], &v.inv_inertia[r.clone()], &v.ref_pos[r]);
    let (wrench, mark, omega, pos) = (&wrench[..len], &mark[..len], &mut omega[..len], &pos[..len]);
    let mut worst: f64 = 0.0;
    for k in 0..len {
        if body[k] == crate::particles::NO_BODY && movable[k] {
            let dv = if mark[k] {
                let wr = &wrench[k];
                omega[k] += wr.torque * (inv_inertia[k] * v.half);
                (wr.force * inv_mass[k] + v.g) * v.half
            } else {
                omega[k] += DVec3::ZERO;
                dv0
            };
            let v1 = vel[k] + dv;
            vel[k] = v1;
            let next = pos[k] + (v1 + dv) * v.dt;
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
    let dv0 = (DVec3::ZERO + v.g) * v.half;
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
            let wr = &wrench[k];
            (
                (wr.force * inv_mass[k] + v.g) * v.half,
                wr.torque * (inv_inertia[k] * v.half),
            )
        } else {
            (dv0, DVec3::ZERO)
        };
        let w = vel[k] + dv;
        omega[k] += dw;
        let p = pos[k] + w * v.dt;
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
    let with_damping = !win.damp_main.is_empty();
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
            if h.xi != DVec3::ZERO {
                *h = ContactHistory::default();
            }
            continue;
        }
        if dist2 == 0.0 {
            continue; // coincident centres: no defined normal this step
        }
        let (vi, wi) = v.pred(win, i);
        let (vj, oj) = v.pred(win, j);
        let (mi, ii, mat_i) = (v.mass[i], v.inv_inertia[i], v.material[i]);
        let dist = dist2.sqrt();
        let n = d / dist;
        let overlap = sum_r - dist;
        let li = ri - 0.5 * overlap;
        let lj = rj - 0.5 * overlap;
        let v_rel = (vi + wi.cross(n * li)) - (vj - oj.cross(n * lj));
        let ((vhi, whi), (vhj, whj)) = (win.half_step(i), win.half_step(j));
        let v_rel_half = (vhi + whi.cross(n * li)) - (vhj - whj.cross(n * lj));
        let params: &PairParams = pass.pairs.get(mat_i, v.material[j]);
        let input = ContactInput {
            normal: n,
            overlap,
            r_eff: ri * rj / sum_r,
            m_eff: effective_mass(mi, v.mass[j]),
            v_rel,
            v_rel_half,
            omega_rel: wi - oj,
            inv_inertia_sum: ii + v.inv_inertia[j],
        };
        if let Some(out) = resolve(&input, params, pass.model, pass.dt, h) {
            any = true;
            let t_i = (n * li).cross(out.tangential) + out.rolling_torque;
            let t_j = (n * lj).cross(out.tangential) - out.rolling_torque;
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
            if v.body[i] != crate::particles::NO_BODY && !win.damp_main.is_empty() {
                win.add_damping(i, out.damping);
            }
            let load = &mut on_walls[wall_idx];
            load.force -= out.force;
            load.power += out.force.dot(c.surface_velocity) + out.rolling_torque.dot(c.omega);
        }
    }
    near
}
