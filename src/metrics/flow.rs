//! Mass flow under the roller and deposition times (Fig. 6c, Fig. 7), and binned fields in
//! the roller frame.

use super::BodySample;

/// Deposition state of one body that has crossed into the bed.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
enum Deposit {
    /// Crossed at `t`, moving.
    Moving { crossed: f64 },
    /// Crossed at `crossed`, at rest since `since`.
    Resting { crossed: f64, since: f64 },
    /// Deposited: the time from crossing to the start of its final rest.
    Done,
}

/// Tracks bodies crossing x' = 0 backwards (into the bed) and their deposition.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct FlowTracker {
    prev: Vec<f64>,
    state: Vec<Option<Deposit>>,
    /// Mass crossed backwards since the tracker started (kg).
    pub crossed_mass_kg: f64,
    /// Deposition times found (s).
    pub deposition_times_s: Vec<f64>,
}

impl FlowTracker {
    /// Feeds one sample at time `t`: `x_roller` is the lowest line's x. Returns the mass that
    /// crossed backwards since the previous sample (kg).
    pub fn sample(&mut self, t: f64, bodies: &[BodySample], x_roller: f64, rest_speed: f64, rest_window: f64) -> f64 {
        let mut crossed = 0.0;
        for b in bodies {
            let k = b.key as usize;
            if self.prev.len() <= k {
                self.prev.resize(k + 1, f64::NAN);
                self.state.resize(k + 1, None);
            }
            let xp = b.com.x - x_roller;
            let before = self.prev[k];
            if before > 0.0 && xp <= 0.0 {
                crossed += b.mass;
                self.state[k] = Some(Deposit::Moving { crossed: t });
            }
            self.prev[k] = xp;
            let slow = b.vel.length() < rest_speed;
            self.state[k] = match self.state[k] {
                Some(Deposit::Moving { crossed }) if slow => Some(Deposit::Resting { crossed, since: t }),
                Some(Deposit::Resting { crossed, .. }) if !slow => Some(Deposit::Moving { crossed }),
                Some(Deposit::Resting { crossed, since }) if t - since >= rest_window => {
                    self.deposition_times_s.push(since - crossed);
                    Some(Deposit::Done)
                }
                other => other,
            };
        }
        self.crossed_mass_kg += crossed;
        crossed
    }

    /// Bodies that crossed but have not come to rest yet.
    pub fn pending(&self) -> usize {
        self.state
            .iter()
            .filter(|s| matches!(s, Some(Deposit::Moving { .. } | Deposit::Resting { .. })))
            .count()
    }
}

/// A time-averaged field on a regular 2-D grid (e.g. u_x on x'–z).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Bins {
    /// Lower corner (a, b).
    pub lo: (f64, f64),
    /// Bin size (a, b).
    pub size: (f64, f64),
    /// Bins along a and b.
    pub n: (usize, usize),
    sum: Vec<f64>,
    weight: Vec<f64>,
    count: Vec<u64>,
}

impl Bins {
    /// An empty grid.
    pub fn new(lo: (f64, f64), size: (f64, f64), n: (usize, usize)) -> Bins {
        let len = n.0 * n.1;
        Bins {
            lo,
            size,
            n,
            sum: vec![0.0; len],
            weight: vec![0.0; len],
            count: vec![0; len],
        }
    }

    /// Adds `value` with `weight` at (a, b), if inside.
    pub fn add(&mut self, a: f64, b: f64, value: f64, weight: f64) {
        let ia = ((a - self.lo.0) / self.size.0).floor();
        let ib = ((b - self.lo.1) / self.size.1).floor();
        if ia < 0.0 || ib < 0.0 || ia >= self.n.0 as f64 || ib >= self.n.1 as f64 {
            return;
        }
        let k = ia as usize * self.n.1 + ib as usize;
        self.sum[k] += value * weight;
        self.weight[k] += weight;
        self.count[k] += 1;
    }

    /// Weighted mean of bin (ia, ib) and its sample count; NaN when empty.
    pub fn mean(&self, ia: usize, ib: usize) -> (f64, u64) {
        let k = ia * self.n.1 + ib;
        if self.weight[k] > 0.0 {
            (self.sum[k] / self.weight[k], self.count[k])
        } else {
            (f64::NAN, 0)
        }
    }

    /// Centre of bin (ia, ib).
    pub fn centre(&self, ia: usize, ib: usize) -> (f64, f64) {
        (
            self.lo.0 + (ia as f64 + 0.5) * self.size.0,
            self.lo.1 + (ib as f64 + 0.5) * self.size.1,
        )
    }
}
