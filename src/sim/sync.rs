//! Fibres ↔ elements: a rigid fibre's elements written from its centre of mass, orientation,
//! velocity and angular velocity.

use super::*;

/// Writes fibre elements' state from their fibres: position c + a·offset, velocity
/// v + ω × r, angular velocity ω; with `with_pred`, also the predicted velocity (the
/// predicted ω stays the fibre's). Returns the largest squared displacement of a fibre
/// element since the last build.
pub(super) fn sync_fibre_elements(e: &mut Elements, f: &Fibres, with_pred: bool) -> f64 {
    if f.is_empty() {
        return 0.0;
    }
    let (body, offset, ref_pos) = (&e.body, &e.axial_offset_m, &e.ref_pos);
    e.pos
        .par_chunks_mut(CHUNK)
        .zip(e.vel.par_chunks_mut(CHUNK))
        .zip(e.omega.par_chunks_mut(CHUNK))
        .zip(e.vel_pred.par_chunks_mut(CHUNK))
        .enumerate()
        .with_min_len(if f.serial { usize::MAX } else { 1 })
        .map(|(c, (((pos, vel), omega), vp))| {
            let first = c * CHUNK;
            let (offset, ref_pos) = (&offset[first..first + pos.len()], &ref_pos[first..first + pos.len()]);
            let mut worst: f64 = 0.0;
            fibre_runs(f, body, first, pos.len(), |run, b, a| {
                let (com, v, w) = (f.com[b], f.vel[b], f.omega[b]);
                for k in run.clone() {
                    let r = a * offset[k];
                    pos[k] = com + r;
                    vel[k] = v + w.cross(r);
                    omega[k] = w;
                    worst = farther(worst, pos[k].distance_squared(ref_pos[k]));
                }
                if with_pred {
                    // (The predicted ω is the fibre's: the force pass reads it there.)
                    let (vp0, wp) = (f.vel_pred[b], f.omega_pred[b]);
                    for k in run {
                        vp[k] = vp0 + wp.cross(a * offset[k]);
                    }
                }
            });
            worst
        })
        .reduce(|| 0.0, f64::max)
}

/// Calls `each(run, b, a)` for each run of the elements of one unfrozen fibre among
/// `first..first + len` (`run` counts from 0): b their fibre, a its axis, so an element k of
/// the run has the arm r = a·offset from the fibre's centre of mass. A fibre's elements are
/// contiguous, so a run is a whole fibre except where a chunk boundary cuts one.
#[inline]
pub(super) fn fibre_runs(
    f: &Fibres,
    body: &[u32],
    first: usize,
    len: usize,
    mut each: impl FnMut(std::ops::Range<usize>, usize, DVec3),
) {
    let body = &body[first..first + len];
    let mut k = 0;
    while k < len {
        let b = body[k];
        let end = k + 1 + body[k + 1..].iter().take_while(|&&o| o == b).count();
        // A frozen fibre's elements hold what a sync would write: their place from the last
        // sync before the freeze (the fibre has not moved since) and zero velocities
        // (`set_frozen` writes them).
        if b != NO_BODY && !f.frozen[b as usize] {
            each(k..end, b as usize, crate::bodies::axis(f.quat[b as usize]));
        }
        k = end;
    }
}

/// After the fibres' second half kick: writes their elements' velocities and angular
/// velocities only (positions have not changed since `sync_fibre_elements`; the same
/// r = a·offset gives the same bits).
pub(super) fn sync_fibre_velocities(e: &mut Elements, f: &Fibres) {
    if f.is_empty() {
        return;
    }
    let (body, offset) = (&e.body, &e.axial_offset_m);
    e.vel
        .par_chunks_mut(CHUNK)
        .zip(e.omega.par_chunks_mut(CHUNK))
        .enumerate()
        .with_min_len(if f.serial { usize::MAX } else { 1 })
        .for_each(|(c, (vel, omega))| {
            let first = c * CHUNK;
            let offset = &offset[first..first + vel.len()];
            fibre_runs(f, body, first, vel.len(), |run, b, a| {
                let (v, w) = (f.vel[b], f.omega[b]);
                for k in run {
                    vel[k] = v + w.cross(a * offset[k]);
                    omega[k] = w;
                }
            });
        });
}
