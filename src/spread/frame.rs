//! The run's state as a [`RenderFrame`] for the renderer (offscreen PNGs and the explorer).

use super::{SpreadRun, Stage};
use crate::particles::NO_BODY;
use crate::render::{ContactSegment, DomainBox, ElementData, RenderFrame, RollerPose, Species};

impl SpreadRun {
    /// Positions, species, velocities, per-body coordination, the force network (when
    /// `forces`), the roller and the domain.
    pub fn render_frame(&self, forces: bool) -> RenderFrame {
        let e = &self.sim.elements;
        let n = e.len();
        let records = self.sim.contact_records();
        // Coordination per body (distinct partner bodies), written to each of its elements.
        let body_of = |i: usize| {
            if e.body[i] == NO_BODY {
                e.tag[i]
            } else {
                e.tag[self.sim.fibres.first[e.body[i] as usize] as usize]
            }
        };
        let mut pairs: Vec<(u32, u32)> = records
            .iter()
            .map(|c| (body_of(c.elements.0), body_of(c.elements.1)))
            .filter(|(a, b)| a != b)
            .collect();
        pairs.iter_mut().for_each(|p| *p = (p.0.min(p.1), p.0.max(p.1)));
        pairs.sort_unstable();
        pairs.dedup();
        let mut count: Vec<u16> = vec![0; self.sim.next_tag() as usize];
        for &(a, b) in &pairs {
            count[a as usize] = count[a as usize].saturating_add(1);
            count[b as usize] = count[b as usize].saturating_add(1);
        }
        let f32v = |v: glam::DVec3| [v.x as f32, v.y as f32, v.z as f32];
        let mut elements = ElementData {
            position_m: Vec::with_capacity(n),
            radius_m: Vec::with_capacity(n),
            species: Vec::with_capacity(n),
            velocity_m_s: Vec::with_capacity(n),
            coordination: Vec::with_capacity(n),
        };
        for i in 0..n {
            elements.position_m.push(f32v(e.pos[i]));
            elements.radius_m.push(e.radius[i] as f32);
            let fixed = e.inv_mass[i] == 0.0 && e.body[i] == NO_BODY;
            elements.species.push(if fixed || e.frozen[i] {
                Species::Frozen
            } else if e.material[i] == 1 {
                Species::CarbonFibre
            } else {
                Species::Pa12
            });
            elements.velocity_m_s.push(f32v(e.vel[i]));
            elements.coordination.push(count[body_of(i) as usize]);
        }
        let contacts = if forces {
            records
                .iter()
                .map(|c| ContactSegment {
                    a_m: f32v(c.centres.0),
                    b_m: f32v(c.centres.1),
                    force_n: c.force_n as f32,
                })
                .collect()
        } else {
            Vec::new()
        };
        let r = self.roller();
        RenderFrame {
            elements,
            contacts,
            roller: Some(RollerPose {
                centre_x_m: r.centre_x_m as f32,
                centre_z_m: r.centre_z_m as f32,
                radius_m: r.radius_m as f32,
                angle_rad: r.angle_rad as f32,
            }),
            domain: DomainBox {
                x_min_m: 0.0,
                x_max_m: self.layout.length_m as f32,
                y_width_m: self.layout.width_m as f32,
                layer_m: self.layout.gap_m as f32,
            },
            time_s: self.sim.time_s,
        }
    }

    /// True once the pile has settled.
    pub fn settled(&self) -> bool {
        self.stage != Stage::Settling
    }
}
