//! The blow-up watchdog: a check of the current state that names the element, the step and
//! the contact when something has gone numerically wrong, instead of letting the run go on
//! writing garbage. It reads the state only (no forces), so calling it every few thousand
//! steps costs about one pass over the elements and the neighbour list.

use super::Simulation;
use crate::error::SimError;
use crate::walls::WallShape;

/// Limits of [`Simulation::check_health`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HealthLimits {
    /// Largest speed of any element (m/s).
    pub max_speed_m_s: f64,
    /// Largest overlap of a contact as a fraction of the smaller radius (a wall counts as
    /// the larger partner). A Hertz contact at the impact speeds of spreading overlaps by
    /// about 1 % of the radius, but a fibre jammed across the gap under the roller was
    /// measured at 0.77 (tests/hard_cases.rs, case 1) and stayed stable; at one radius an
    /// element's centre reaches the partner's surface.
    pub max_overlap_fraction: f64,
    /// Energy limit: the total energy may exceed E(0) + Σ wall work by at most this
    /// fraction of |E(0)| + Σ |wall work| (f64::INFINITY: no energy check).
    pub energy_margin_fraction: f64,
}

impl Default for HealthLimits {
    fn default() -> Self {
        HealthLimits {
            max_speed_m_s: 100.0,
            max_overlap_fraction: 1.0,
            energy_margin_fraction: 1.0,
        }
    }
}

/// The partner of a contact: an element (its tag) or a wall (its index), named only when
/// a finding is reported (the watchdog runs every few hundred steps).
#[derive(Clone, Copy)]
enum Partner {
    Element(u32),
    Wall(usize),
}

/// The deepest contact of one element: the overlap fraction and the partner.
#[derive(Clone, Copy)]
struct Deepest {
    fraction: f64,
    partner: Partner,
}

impl Simulation {
    /// Name of wall `w` in diagnostics.
    /// Element i's deepest overlap with a wall (wall index, overlap in m), if it overlaps
    /// one: r − z for the substrate, R + r − |centre − axis| for the roller.
    pub(crate) fn deepest_wall_overlap(&self, i: usize) -> Option<(usize, f64)> {
        let e = &self.elements;
        let (p, r) = (e.pos[i], e.radius[i]);
        let mut best: Option<(usize, f64)> = None;
        for (w, (shape, _)) in self.walls.iter().enumerate() {
            let overlap = match shape {
                WallShape::Substrate => r - p.z,
                WallShape::Roller(ro) => {
                    ro.radius_m + r - ((p.x - ro.centre_x_m).powi(2) + (p.z - ro.centre_z_m).powi(2)).sqrt()
                }
            };
            if overlap > 0.0 && best.is_none_or(|(_, o)| overlap > o) {
                best = Some((w, overlap));
            }
        }
        best
    }

    pub(crate) fn wall_name(&self, w: usize) -> String {
        match self.walls.get(w).map(|x| &x.0) {
            Some(WallShape::Substrate) => "the substrate".into(),
            Some(WallShape::Roller(_)) => "the roller".into(),
            None => format!("wall {w}"),
        }
    }

    /// One element in a finding: what it is (a PA12 sphere or a fibre's element), where it
    /// is, and its deepest wall contact, so that a jam can be told from a blow-up.
    fn describe_element(&self, i: usize) -> String {
        let e = &self.elements;
        let axis = match e.body[i] {
            crate::particles::NO_BODY => String::new(),
            b => format!(
                ", axis {:.2?}",
                (self.fibres.quat[b as usize] * glam::DVec3::Z).to_array()
            ),
        };
        let what = format!("{}{axis}", self.body_name(i));
        let wall = self
            .deepest_wall_overlap(i)
            .map(|(w, o)| format!(", {:.2} of its radius into {}", o / e.radius[i], self.wall_name(w)))
            .unwrap_or_default();
        let roller = self.walls.iter().find_map(|(s, _)| match s {
            WallShape::Roller(r) => Some(format!(
                ", roller axis at x = {:.4} mm, z = {:.1} µm",
                r.centre_x_m * 1e3,
                r.centre_z_m * 1e6
            )),
            WallShape::Substrate => None,
        });
        format!(
            "{what} at x = {:.4} mm, z = {:.1} µm{wall}{}",
            e.pos[i].x * 1e3,
            e.pos[i].z * 1e6,
            roller.unwrap_or_default()
        )
    }

    fn partner_name(&self, p: Partner) -> String {
        match p {
            Partner::Element(tag) => format!("element {tag}"),
            Partner::Wall(w) => self.wall_name(w),
        }
    }

    fn blowup(&self, i: usize, contact: Option<String>, cause: String) -> SimError {
        SimError::Blowup {
            step: self.steps,
            element: self.elements.tag[i],
            contact,
            cause,
        }
    }

    /// The deepest contact of every element (overlap / smaller radius), pairs and walls.
    fn deepest_contacts(&self) -> Vec<Option<Deepest>> {
        let e = &self.elements;
        let mut out: Vec<Option<Deepest>> = (0..e.len()).map(|_| None).collect();
        let mut offer = |i: usize, fraction: f64, partner: Partner| {
            if fraction > 0.0 && out[i].as_ref().is_none_or(|d| fraction > d.fraction) {
                out[i] = Some(Deepest { fraction, partner });
            }
        };
        self.for_each_listed_overlap(|i, j, _, overlap| {
            let f = overlap / e.radius[i].min(e.radius[j]);
            offer(i, f, Partner::Element(e.tag[j]));
            offer(j, f, Partner::Element(e.tag[i]));
        });
        for i in 0..e.len() {
            if e.frozen[i] || (e.inv_mass[i] == 0.0 && e.body[i] == crate::particles::NO_BODY) {
                continue; // fixed and frozen elements meet no wall
            }
            for (w, (shape, _)) in self.walls.iter().enumerate() {
                if let Some(c) = shape.contact(e.pos[i], e.radius[i], 0.0) {
                    offer(i, c.overlap / e.radius[i], Partner::Wall(w));
                }
            }
        }
        out
    }

    /// The watchdog: Err([`SimError::Blowup`]) naming the element (tag), the step, the
    /// contact and the cause when a position, velocity or spin is not finite, an element is
    /// faster than the speed limit, its centre has passed into the substrate or the roller
    /// (tunnelling), a contact overlaps by more than the limit, or the total energy exceeds
    /// E(0) + Σ wall work by more than the margin. Checks in that order; the first finding
    /// is reported.
    pub fn check_health(&self, limits: &HealthLimits) -> Result<(), SimError> {
        let e = &self.elements;
        for i in 0..e.len() {
            if !(e.pos[i].is_finite() && e.vel[i].is_finite() && e.omega[i].is_finite()) {
                return Err(self.blowup(
                    i,
                    None,
                    format!(
                        "non-finite state: position {:?} m, velocity {:?} m/s, spin {:?} rad/s",
                        e.pos[i], e.vel[i], e.omega[i]
                    ),
                ));
            }
        }
        let deepest = self.deepest_contacts();
        let partner = |i: usize| deepest[i].as_ref().map(|d| self.partner_name(d.partner));
        for i in 0..e.len() {
            let v = e.vel[i].length();
            if v > limits.max_speed_m_s {
                return Err(self.blowup(
                    i,
                    partner(i),
                    format!(
                        "speed {v:.3e} m/s at {:?} m is above the limit of {} m/s",
                        e.pos[i], limits.max_speed_m_s
                    ),
                ));
            }
        }
        for i in 0..e.len() {
            if e.frozen[i] || (e.inv_mass[i] == 0.0 && e.body[i] == crate::particles::NO_BODY) {
                continue;
            }
            for (w, (shape, _)) in self.walls.iter().enumerate() {
                let (inside, depth) = match shape {
                    WallShape::Substrate => (e.pos[i].z < 0.0, -e.pos[i].z),
                    WallShape::Roller(r) => {
                        let d = ((e.pos[i].x - r.centre_x_m).powi(2) + (e.pos[i].z - r.centre_z_m).powi(2)).sqrt();
                        (d < r.radius_m, r.radius_m - d)
                    }
                };
                if inside {
                    return Err(self.blowup(
                        i,
                        Some(self.wall_name(w)),
                        format!(
                            "tunnelled: its centre {:?} m is {depth:.3e} m inside {}",
                            e.pos[i],
                            self.wall_name(w)
                        ),
                    ));
                }
            }
        }
        for (i, d) in deepest.iter().enumerate() {
            if let Some(d) = d {
                if d.fraction > limits.max_overlap_fraction {
                    return Err(self.blowup(
                        i,
                        Some(self.partner_name(d.partner)),
                        format!(
                            "overlap {:.3} of the smaller radius is above the limit of {} ({}{})",
                            d.fraction,
                            limits.max_overlap_fraction,
                            self.describe_element(i),
                            match d.partner {
                                Partner::Element(tag) => e
                                    .tag
                                    .iter()
                                    .position(|&t| t == tag)
                                    .map(|j| format!("; partner: {}", self.describe_element(j)))
                                    .unwrap_or_default(),
                                Partner::Wall(_) => String::new(),
                            }
                        ),
                    ));
                }
            }
        }
        if limits.energy_margin_fraction.is_finite() && !e.is_empty() {
            let now = self.energies().total();
            let work: f64 = self.wall_work_j.iter().sum();
            let scale = self.initial_energy_j.abs() + self.wall_work_j.iter().map(|w| w.abs()).sum::<f64>();
            let ceiling = self.initial_energy_j + work + limits.energy_margin_fraction * scale;
            if !now.is_finite() || now > ceiling {
                // Name the element with the most kinetic energy and its deepest contact.
                let ke = |i: usize| {
                    0.5 * e.mass[i].min(f64::MAX) * e.vel[i].length_squared()
                        + 0.5 * e.omega[i].length_squared() / e.inv_inertia[i].max(f64::MIN_POSITIVE)
                };
                let i = (0..e.len())
                    .filter(|&i| e.inv_mass[i] > 0.0 || e.body[i] != crate::particles::NO_BODY)
                    .max_by(|&a, &b| ke(a).total_cmp(&ke(b)))
                    .unwrap_or(0);
                return Err(self.blowup(
                    i,
                    partner(i),
                    format!(
                        "total energy {now:.4e} J is above E(0) + wall work + margin = {:.4e} + {work:.4e} + {:.4e} J (the element named has the most kinetic energy)",
                        self.initial_energy_j,
                        limits.energy_margin_fraction * scale
                    ),
                ));
            }
        }
        Ok(())
    }
}

impl Simulation {
    /// The deepest overlap of any contact, pairs and walls, as a fraction of the smaller
    /// radius (0 when nothing touches).
    pub fn max_overlap_fraction(&self) -> f64 {
        self.deepest_contacts()
            .iter()
            .flatten()
            .map(|d| d.fraction)
            .fold(0.0, f64::max)
    }

    /// Resolves overlaps that elements were inserted with: steps with every body's speed
    /// capped at `max_speed_m_s` (a sphere's spin at ω r ≤ the cap, a fibre's at ω × half
    /// length ≤ the cap) until the elastic energy left in the contacts could not push the
    /// lightest body past half the cap (½ m_min (½ v_cap)²), or `max_steps` have been taken.
    /// The cap only removes kinetic energy, so the energy balance still holds. Returns the
    /// steps taken; Err(Blowup) when the overlaps are still not resolved after `max_steps`.
    pub fn relax_overlaps(&mut self, max_speed_m_s: f64, max_steps: u64) -> Result<u64, SimError> {
        crate::error::check_positive("relax_overlaps.max_speed_m_s", max_speed_m_s, "m/s")?;
        if !self.ready {
            self.prepare()?;
        }
        let e = &self.elements;
        let m_min = (0..e.len())
            .filter(|&i| e.body[i] == crate::particles::NO_BODY && e.inv_mass[i] > 0.0)
            .map(|i| e.mass[i])
            .chain(self.fibres.mass.iter().copied())
            .fold(f64::INFINITY, f64::min);
        if !m_min.is_finite() {
            return Ok(0);
        }
        let quiet = 0.5 * m_min * (0.5 * max_speed_m_s).powi(2);
        for k in 0..max_steps {
            if k % 10 == 0 && self.energies().elastic <= quiet {
                return Ok(k);
            }
            self.step()?;
            self.cap_speeds(max_speed_m_s);
        }
        if self.energies().elastic <= quiet {
            return Ok(max_steps);
        }
        let worst = self
            .deepest_contacts()
            .into_iter()
            .enumerate()
            .filter_map(|(i, d)| d.map(|d| (i, d)))
            .max_by(|a, b| a.1.fraction.total_cmp(&b.1.fraction));
        let (i, d) = worst.map(|(i, d)| (i, Some(d))).unwrap_or((0, None));
        let frac = d.as_ref().map(|d| d.fraction).unwrap_or(0.0);
        Err(self.blowup(
            i.min(self.elements.len().saturating_sub(1)),
            d.map(|d| self.partner_name(d.partner)),
            format!("inserted overlaps not resolved after {max_steps} steps (deepest {frac:.3} of the radius)"),
        ))
    }

    /// Scales down every body's velocity and spin to the speed cap (see `relax_overlaps`).
    fn cap_speeds(&mut self, cap: f64) {
        self.next_drift = None;
        let e = &mut self.elements;
        for i in 0..e.len() {
            if e.body[i] != crate::particles::NO_BODY || e.inv_mass[i] == 0.0 || e.frozen[i] {
                continue;
            }
            let v = e.vel[i].length();
            if v > cap {
                e.vel[i] *= cap / v;
            }
            let w = e.omega[i].length() * e.radius[i];
            if w > cap {
                e.omega[i] *= cap / w;
            }
        }
        let f = &mut self.fibres;
        for b in 0..f.len() {
            if f.frozen[b] {
                continue;
            }
            let v = f.vel[b].length();
            if v > cap {
                f.vel[b] *= cap / v;
            }
            let w = f.omega[b].length() * f.half_extent_m[b];
            if w > cap {
                let s = cap / w;
                f.omega[b] *= s;
                f.ang_mom[b] *= s;
            }
        }
        super::sync_fibre_elements(&mut self.elements, &self.fibres, false);
    }
}
