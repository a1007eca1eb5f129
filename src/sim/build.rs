//! Building a simulation: walls, spheres, fixed spheres and rigid fibres added before
//! (or between) steps, each element given its material and a stable tag.

use super::*;

impl Simulation {
    /// Adds a wall (before the first step). Returns its index.
    pub fn add_wall(&mut self, shape: WallShape, material: WallMaterial) -> Result<usize, SimError> {
        if !self.elements.is_empty() {
            return Err(SimError::invalid("walls", "walls must be added before elements"));
        }
        material.validate(&format!("walls[{}]", self.walls.len()))?;
        let params = material.pair_params(&self.species);
        self.walls.push((shape, params));
        self.wall_materials.push(material);
        self.ready = false;
        Ok(self.walls.len() - 1)
    }

    /// The shape of wall `k` (e.g. to move the roller).
    pub fn wall_shape(&self, k: usize) -> Option<&WallShape> {
        self.walls.get(k).map(|w| &w.0)
    }

    /// Mutable shape of wall `k`.
    pub fn wall_shape_mut(&mut self, k: usize) -> Option<&mut WallShape> {
        self.walls.get_mut(k).map(|w| &mut w.0)
    }

    /// Adds a free sphere; returns its stable tag.
    pub fn add_sphere(
        &mut self,
        pos: DVec3,
        vel: DVec3,
        omega: DVec3,
        radius: f64,
        species: u16,
    ) -> Result<u32, SimError> {
        let m = self.sphere_material(radius, species, pos)?;
        let mass = m.density_kg_m3 * 4.0 / 3.0 * PI * radius.powi(3);
        let inertia = 0.4 * mass * radius * radius;
        Ok(self.push_element(
            pos,
            vel,
            omega,
            radius,
            mass,
            1.0 / mass,
            1.0 / inertia,
            species,
            NO_BODY,
        ))
    }

    /// Adds a fixed sphere (a contact partner that never moves, e.g. a frozen substrate layer).
    pub fn add_fixed_sphere(&mut self, pos: DVec3, radius: f64, species: u16) -> Result<u32, SimError> {
        self.sphere_material(radius, species, pos)?;
        Ok(self.push_element(
            pos,
            DVec3::ZERO,
            DVec3::ZERO,
            radius,
            f64::INFINITY,
            0.0,
            0.0,
            species,
            NO_BODY,
        ))
    }

    /// Adds a rigid fibre of `n` elements of radius `radius` with centre spacing `spacing`,
    /// centred at `com` along `axis_dir`; returns its index (the elements' `body`).
    #[allow(clippy::too_many_arguments)]
    pub fn add_fibre(
        &mut self,
        com: DVec3,
        axis_dir: DVec3,
        vel: DVec3,
        omega: DVec3,
        n: usize,
        radius: f64,
        spacing: f64,
        species: u16,
    ) -> Result<u32, SimError> {
        let m = self.sphere_material(radius, species, com)?;
        crate::error::check_positive("fibre.spacing_m", spacing, "m")?;
        if n == 0 || n > 100_000 {
            return Err(SimError::invalid(
                "fibre.elements",
                format!("{n} must be in 1..=100000"),
            ));
        }
        let len = axis_dir.length();
        if !(len.is_finite() && len > 0.0) {
            return Err(SimError::invalid("fibre.axis", "must be a finite non-zero vector"));
        }
        let a = axis_dir / len;
        let props = union_properties(n, radius, spacing);
        let mass = m.density_kg_m3 * props.volume_m3;
        let (i1, i3) = (m.density_kg_m3 * props.transverse_m5, m.density_kg_m3 * props.axial_m5);
        let q = glam::DQuat::from_rotation_arc(DVec3::Z, a);
        let b = self.fibres.len() as u32;
        let f = &mut self.fibres;
        let l = {
            // L = I ω with I = I₁(1 − aaᵀ) + I₃ aaᵀ.
            let w_ax = a * omega.dot(a);
            (omega - w_ax) * i1 + w_ax * i3
        };
        f.com.push(com);
        f.vel.push(vel);
        f.ang_mom.push(l);
        f.omega.push(crate::bodies::omega_of(l, q, i1, i3));
        f.quat.push(q);
        f.mass.push(mass);
        f.inertia_transverse.push(i1);
        f.inertia_axial.push(i3);
        f.first.push(self.elements.len() as u32);
        f.count.push(n as u32);
        f.wrench.push(Default::default());
        f.vel_pred.push(vel);
        f.omega_pred.push(omega);
        f.ang_mom_pred.push(l);
        f.damping_rate.push([0.0; 3]);
        f.half_extent_m.push(0.5 * (n as f64 - 1.0) * spacing);
        f.frozen.push(false);
        for k in 0..n {
            let off = (k as f64 - 0.5 * (n as f64 - 1.0)) * spacing;
            let r = a * off;
            self.push_element(
                com + r,
                vel + omega.cross(r),
                omega,
                radius,
                mass,
                0.0,
                1.0 / i3,
                species,
                b,
            );
            if let Some(o) = self.elements.axial_offset_m.last_mut() {
                *o = off;
            }
        }
        Ok(b)
    }

    pub(super) fn sphere_material(&self, radius: f64, species: u16, pos: DVec3) -> Result<Material, SimError> {
        crate::error::check_positive("element.radius_m", radius, "m")?;
        if !pos.is_finite() {
            return Err(SimError::invalid("element.position_m", "must be finite"));
        }
        self.species.get(species as usize).copied().ok_or_else(|| {
            SimError::invalid(
                "element.species",
                format!("{species} is not one of the {} species", self.species.len()),
            )
        })
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn push_element(
        &mut self,
        pos: DVec3,
        vel: DVec3,
        omega: DVec3,
        radius: f64,
        mass: f64,
        inv_mass: f64,
        inv_inertia: f64,
        species: u16,
        body: u32,
    ) -> u32 {
        let tag = self.next_tag;
        self.next_tag += 1;
        self.elements.push(
            pos,
            vel,
            omega,
            radius,
            mass,
            inv_mass,
            inv_inertia,
            species,
            tag,
            body,
            self.walls.len(),
        );
        self.ready = false;
        tag
    }

    /// Index of the element with stable tag `tag`, if present.
    pub fn index_of(&mut self, tag: u32) -> Option<usize> {
        if !self.ready {
            self.prepare().ok()?;
        }
        self.tag_index
            .get(tag as usize)
            .copied()
            .filter(|&i| i != u32::MAX)
            .map(|i| i as usize)
    }
}
