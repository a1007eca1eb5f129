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
            let mut worst: f64 = 0.0;
            fibre_arms(f, body, offset, c * CHUNK, pos.len(), |k, b, r| {
                let i = c * CHUNK + k;
                pos[k] = f.com[b] + r;
                vel[k] = f.vel[b] + f.omega[b].cross(r);
                omega[k] = f.omega[b];
                if with_pred {
                    // (The predicted ω is the fibre's: the force pass reads it there.)
                    vp[k] = f.vel_pred[b] + f.omega_pred[b].cross(r);
                }
                worst = farther(worst, pos[k].distance_squared(ref_pos[i]));
            });
            worst
        })
        .reduce(|| 0.0, f64::max)
}

/// Calls `each(k, b, r)` for the elements of unfrozen fibres among `first..first + len` (k
/// from 0): b their fibre, r = a·offset their arm from its centre of mass. A fibre's elements are
/// contiguous, so its axis a is computed once per run of them.
#[inline]
pub(super) fn fibre_arms(
    f: &Fibres,
    body: &[u32],
    offset: &[f64],
    first: usize,
    len: usize,
    mut each: impl FnMut(usize, usize, DVec3),
) {
    let (mut last, mut a) = (NO_BODY, DVec3::ZERO);
    for k in 0..len {
        let i = first + k;
        let b = body[i];
        // A frozen fibre's elements hold what a sync would write: their place from the last
        // sync before the freeze (the fibre has not moved since) and zero velocities
        // (`set_frozen` writes them).
        if b == NO_BODY || f.frozen[b as usize] {
            continue;
        }
        if b != last {
            (last, a) = (b, crate::bodies::axis(f.quat[b as usize]));
        }
        each(k, b as usize, a * offset[i]);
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
            fibre_arms(f, body, offset, c * CHUNK, vel.len(), |k, b, r| {
                vel[k] = f.vel[b] + f.omega[b].cross(r);
                omega[k] = f.omega[b];
            });
        });
}
