//! One time step, its stages in order (`step_in_pool`): the fibres' and the free spheres'
//! first half kick and drift, a rebuild where the drift calls for one, the force pass (with
//! the second kick fused in), the fibres' second kick; and `run` / `run_with` over many
//! steps with the pool's threads kept awake.

use super::*;

impl Simulation {
    /// Computes the step's forces into `wrench` (the wrench before moves to `wrench_prev`).
    /// `stored`: the predicted velocities are the stored ones (before the first step);
    /// otherwise a free sphere's are recomputed from `wrench_prev` as `advance` did.
    pub(super) fn compute_forces(&mut self, stored: bool, drift: bool) {
        // The whole of it is timed (its set-up clears per-element arrays too).
        let t0 = std::time::Instant::now();
        let shifts = self.space().shift_table();
        let e = &mut self.elements;
        std::mem::swap(&mut e.wrench, &mut e.wrench_prev);
        std::mem::swap(&mut self.wrench_nonzero, &mut self.wrench_prev_nonzero);
        let nonzero = self.wrench_nonzero.take();
        let view = ElementView {
            ref_pos: &e.ref_pos,
            dt: self.cfg.dt_s,
            vel_pred: &e.vel_pred,
            omega_pred: &e.omega_pred,
            fibre_omega_pred: &self.fibres.omega_pred,
            stored,
            wrench_prev: &e.wrench_prev,
            inv_mass: &e.inv_mass,
            body: &e.body,
            movable: &self.movable,
            g: self.cfg.gravity_m_s2,
            half: 0.5 * self.cfg.dt_s,
            radius: &e.radius,
            mass: &e.mass,
            inv_inertia: &e.inv_inertia,
            material: &e.material,
        };
        let pass = PairPass {
            view,
            pairs: &self.pairs,
            model: self.cfg.model,
            dt: self.cfg.dt_s,
            shifts,
            walls: &self.walls,
            margin: self.cfg.skin_m,
            movable: &self.movable,
            drift_limit: 0.25 * self.cfg.skin_m * self.cfg.skin_m,
        };
        let nl = &mut self.nl;
        let n = e.pos.len();
        let wrench = &mut e.wrench;
        let (pos, vel, omega) = (&mut e.pos, &mut e.vel, &mut e.omega);
        let wall_hist = &mut e.wall_hist;
        if self.wall_touch.len() != n {
            self.wall_touch = vec![true; n];
        }
        let wall_touch = &mut self.wall_touch;
        let damping = &mut self.fibre_damping;
        if self.fibres.is_empty() {
            damping.clear();
        } else if damping.len() != n {
            *damping = vec![0.0; n];
        } else {
            damping.fill(0.0);
        }
        // The marks described the buffer now in `wrench_prev`: clear them; the pass sets
        // those of the wrenches it writes.
        let mark = &mut self.wrench_mark;
        // (With the drift fused in, they describe the wrenches it integrates with: each
        // first-phase task clears those of its range after drifting it.)
        match &self.wrench_prev_nonzero {
            _ if drift => debug_assert_eq!(mark.len(), n),
            Some(old) if mark.len() == n => old.iter().for_each(|&k| mark[k as usize] = false),
            _ => *mark = vec![false; n],
        }
        let (loads, written, next_worst) = self.pool.install(|| {
            let arrays = forces::ForceArrays {
                wrench,
                pos,
                vel,
                omega,
                mark,
                damping,
                wall_hist,
                wall_touch,
            };
            let run = forces::PassRun {
                kick: !stored,
                drift,
                team: &self.team,
                nonzero,
            };
            forces::contact_forces(&pass, nl, arrays, run)
        });
        self.next_drift = (!stored).then_some(NextDrift {
            worst: next_worst,
            dt_s: self.cfg.dt_s,
            gravity_m_s2: self.cfg.gravity_m_s2,
        });
        self.wrench_nonzero = Some(written);
        self.wall_force_n = loads.iter().map(|l| l.force).collect();
        self.wall_power_w = loads.iter().map(|l| l.power).collect();
        self.timings.forces_s += t0.elapsed().as_secs_f64();
    }

    /// Advances one time step (all of it inside one hand-over to the simulation's pool).
    pub fn step(&mut self) -> Result<(), SimError> {
        if !self.ready {
            self.prepare()?;
        }
        let pool = self.pool.clone();
        pool.install(|| self.step_in_pool(true));
        Ok(())
    }

    /// One step. `observed`: someone may read the elements before the next step (the
    /// step is the last of a run, or an observer follows it). Otherwise the fibres'
    /// elements keep the half-step velocities the step began with: their end-of-step
    /// velocities would be written only to be overwritten by the next step's element
    /// update before anything reads them (the next step's force pass reads the half-step
    /// and predicted velocities written there), so the results are the same to the bit.
    pub(super) fn step_in_pool(&mut self, observed: bool) {
        let t_start = std::time::Instant::now();
        let dt = self.cfg.dt_s;
        let g = self.cfg.gravity_m_s2;
        let half = 0.5 * dt;
        let skin_half2 = 0.25 * self.cfg.skin_m * self.cfg.skin_m;
        // The last kick's prediction of the free spheres' drift, if nothing has touched the
        // state or the step since (see `NextDrift`).
        let predicted = self
            .next_drift
            .take()
            .filter(|p| p.dt_s == dt && p.gravity_m_s2 == g && self.wrench_mark.len() == self.elements.len())
            .map(|p| p.worst);
        let e = &mut self.elements;
        let fibres = &mut self.fibres;
        // Fibres and free spheres are integrated independently (disjoint elements), fibres
        // first so that the spheres' drift can wait for the force pass.
        let fibre_worst = if fibres.is_empty() {
            0.0
        } else {
            self.pool.install(|| {
                fibres.advance(g, dt);
                sync_fibre_elements(e, fibres, true)
            })
        };
        // Fused: no rebuild is due, so the force pass drifts the spheres itself, each slab
        // just before its forces. (A pass without slabs has no elements to drift.)
        let fuse =
            predicted.is_some_and(|w| w <= skin_half2) && fibre_worst <= skin_half2 && self.nl.slab_bounds.len() >= 2;
        let mut needs_rebuild = false;
        if !fuse {
            let movable = &self.movable;
            if self.wrench_mark.len() != e.len() {
                self.wrench_mark = vec![true; e.len()];
            }
            let mark = &self.wrench_mark;
            let (team, slab_bounds) = (&self.team, &self.nl.slab_bounds);
            let spheres = self
                .pool
                .install(|| advance(e, movable, mark, g, dt, team, slab_bounds));
            needs_rebuild = spheres.max(fibre_worst) > skin_half2;
        }
        for w in &mut self.walls {
            if let WallShape::Roller(r) = &mut w.0 {
                r.centre_x_m += r.velocity_m_s.x * dt;
                r.centre_z_m += r.velocity_m_s.z * dt;
                r.angle_rad += r.omega_y_rad_s * dt;
            }
        }
        self.timings.integrate_s += t_start.elapsed().as_secs_f64();
        if needs_rebuild {
            let t = std::time::Instant::now();
            self.rebuild();
            self.timings.rebuild_s += t.elapsed().as_secs_f64();
        }
        let power_before = std::mem::take(&mut self.wall_power_w);
        self.compute_forces(false, fuse);
        self.wall_work_j.resize(self.walls.len(), 0.0);
        for ((w, p0), p1) in self.wall_work_j.iter_mut().zip(&power_before).zip(&self.wall_power_w) {
            *w += 0.5 * (p0 + p1) * dt;
        }
        let t_kick = std::time::Instant::now();
        if !self.fibres.is_empty() {
            // Free spheres were kicked in the force pass; fibres need their whole wrench.
            let e = &mut self.elements;
            let fibres = &mut self.fibres;
            let damping = &self.fibre_damping;
            self.pool.install(|| {
                fibres.gather(e.loads(damping));
                fibres.kick(g, half);
                if observed {
                    sync_fibre_velocities(e, fibres);
                }
            });
        }
        self.timings.integrate_s += t_kick.elapsed().as_secs_f64();
        self.time_s += dt;
        self.steps += 1;
    }

    /// Advances `n` steps, all inside one hand-over to the pool.
    /// The elements are read only after the last step (see [`Simulation::step_in_pool`]).
    pub fn run(&mut self, n: u64) -> Result<(), SimError> {
        self.run_steps(n, false, |_| true).map(|_| ())
    }

    /// Advances up to `max_steps` steps inside one hand-over to the pool, calling `observe`
    /// after each; stops early when it returns false. Returns the steps taken.
    pub fn run_with<F>(&mut self, max_steps: u64, observe: F) -> Result<u64, SimError>
    where
        F: FnMut(&mut Simulation) -> bool + Send,
    {
        self.run_steps(max_steps, true, observe)
    }

    /// `run_with`; `every`: each step is observed (else only the last).
    fn run_steps<F>(&mut self, max_steps: u64, every: bool, mut observe: F) -> Result<u64, SimError>
    where
        F: FnMut(&mut Simulation) -> bool + Send,
    {
        if !self.ready {
            self.prepare()?;
        }
        let pool = self.pool.clone();
        Ok(pool.install(|| {
            let step_serial = self.helpers_idle.clone();
            keep_team_awake(pool.current_num_threads(), &step_serial, || {
                for k in 0..max_steps {
                    self.step_in_pool(every || k + 1 == max_steps);
                    if !observe(self) {
                        return k + 1;
                    }
                }
                max_steps
            })
        }))
    }
}

/// Runs `f` on the calling pool thread while the pool's other threads stay awake.
///
/// A step is a handful of short parallel regions (50–150 µs each at 20 000 elements). Between
/// them rayon's idle workers go to sleep, and waking one costs about as much as a region
/// (futex wake-ups are slow in a virtual machine): with 2 threads every phase ran at the
/// 1-thread speed or below. Here each other thread runs a job that keeps taking pool work
/// (`rayon::yield_now`) and spins briefly when there is none, yielding its core to the OS
/// scheduler between spins so an oversubscribed machine is not starved. Only the schedule
/// changes: the work split and every sum are the same, so results stay bit-identical.
///
/// Spinning helpers take cores from anything else that runs: when the simulations running
/// `run_with` in this process together want more threads than the machine has (tests or
/// sweeps in parallel), the helpers are left out and rayon's own sleeping is kept (two
/// 2-thread runs side by side on 2 cores: 5.0–5.4e7 element-steps/s in total without helpers,
/// 4.5–4.9e7 with them).
pub(super) fn keep_team_awake<R: Send>(
    threads: usize,
    step_serial: &std::sync::atomic::AtomicBool,
    f: impl FnOnce() -> R + Send,
) -> R {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    /// Threads of the pools now inside `run_with`, over every simulation of the process.
    static BUSY: AtomicUsize = AtomicUsize::new(0);
    struct Busy(usize);
    impl Drop for Busy {
        fn drop(&mut self) {
            BUSY.fetch_sub(self.0, Ordering::AcqRel);
        }
    }
    let before = BUSY.fetch_add(threads, Ordering::AcqRel);
    let _busy = Busy(threads);
    if threads < 2 {
        return f();
    }
    // Read once: the query reads cgroup files, and this runs every few hundred steps.
    static CORES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    let cores = *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, |c| c.get()));
    if before + threads > cores {
        return f();
    }
    let done = AtomicBool::new(false);
    let started = AtomicUsize::new(0);
    rayon::scope(|s| {
        for _ in 1..threads {
            s.spawn(|_| {
                started.fetch_add(1, Ordering::AcqRel);
                let mut idle = 0u32;
                while !done.load(Ordering::Acquire) {
                    match rayon::yield_now() {
                        Some(rayon::Yield::Executed) => idle = 0,
                        _ if step_serial.load(Ordering::Acquire) => {
                            // The step runs on one thread: leave the core to others (the
                            // calling thread runs any job not taken, so nothing waits). A
                            // short nap costs the running thread: at 5 000 elements with
                            // 200 µs naps a 2-thread pool ran 10–20 % below 1 thread; with
                            // 2 ms as fast.
                            std::thread::sleep(std::time::Duration::from_millis(2));
                        }
                        _ => {
                            idle += 1;
                            if idle.is_multiple_of(64) {
                                std::thread::yield_now();
                            } else {
                                std::hint::spin_loop();
                            }
                        }
                    }
                }
            });
        }
        // The helpers must be running elsewhere before `f` forks: a helper popped by this
        // thread while it waits inside a join would never return.
        while started.load(Ordering::Acquire) < threads - 1 {
            std::thread::yield_now();
        }
        // Release the helpers also when `f` panics, so the panic reaches the caller.
        struct Release<'a>(&'a AtomicBool);
        impl Drop for Release<'_> {
            fn drop(&mut self) {
                self.0.store(true, Ordering::Release);
            }
        }
        let _release = Release(&done);
        f()
    })
}

/// First half kick and drift of free spheres, fused in one pass: v ← v + ½Δt a_n;
/// x ← x + Δt v. (Their prediction v + ½Δt a_n is recomputed by the force pass from
/// `wrench_prev`, with this arithmetic.) Returns the largest squared displacement since the
/// last neighbour build.
///
/// Chunks go to the thread that owns their first element's slab (`team`, see `team.rs`).
pub(super) fn advance(
    e: &mut Elements,
    movable: &[bool],
    mark: &[bool],
    g: DVec3,
    dt: f64,
    team: &team::Team,
    slab_bounds: &[usize],
) -> f64 {
    let half = 0.5 * dt;
    // What a +0 wrench gives: (+0·(1/m) + g)·½Δt, and +0 for the angular increment.
    let dv0 = integrate::gravity_increment(g, half);
    let chunks: Vec<_> = e
        .pos
        .chunks_mut(CHUNK)
        .zip(e.vel.chunks_mut(CHUNK))
        .zip(e.omega.chunks_mut(CHUNK))
        .collect();
    let slab_of = |c: usize| slab_bounds.partition_point(|&b| b <= c * CHUNK).saturating_sub(1);
    let queues = team.queues(chunks.len(), slab_of);
    let (body, wrench, inv_mass, inv_inertia, ref_pos) = (&e.body, &e.wrench, &e.inv_mass, &e.inv_inertia, &e.ref_pos);
    team::run_owned(&queues, chunks, |c, ((pos, vel), omega)| {
        let base = c * CHUNK;
        let len = pos.len();
        let r = base..base + len;
        // Same-length slices, so the loop indexes them without bounds checks.
        let (body, movable, wrench) = (&body[r.clone()], &movable[r.clone()], &wrench[r.clone()]);
        let mark = &mark[r.clone()];
        let (inv_mass, inv_inertia, ref_pos) = (&inv_mass[r.clone()], &inv_inertia[r.clone()], &ref_pos[r]);
        let (vel, omega) = (&mut vel[..len], &mut omega[..len]);
        let mut worst: f64 = 0.0;
        for k in 0..len {
            if body[k] != NO_BODY || !movable[k] {
                continue;
            }
            let (dv, dw) = if mark[k] {
                integrate::kick_increment(&wrench[k], inv_mass[k], inv_inertia[k], g, half)
            } else {
                (dv0, DVec3::ZERO)
            };
            let v = vel[k] + dv;
            let w = omega[k] + dw;
            let p = integrate::drift(pos[k], v, dt);
            vel[k] = v;
            omega[k] = w;
            pos[k] = p;
            worst = farther(worst, p.distance_squared(ref_pos[k]));
        }
        worst
    })
    .into_iter()
    .fold(0.0, f64::max)
}
