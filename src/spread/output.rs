//! The `run` output directory (INTERFACE.md): summary.json, timeseries.csv, contacts.csv,
//! ux_field.csv, heightmap.png and plots/*.png (plotters, axes with units).

use super::{SpreadRun, ROLLER};
use crate::error::SimError;
use crate::metrics::{median_p90, packing, packing_by_half, HeightMap};
use crate::particles::NO_BODY;
use crate::table::Table;
use plotters::prelude::*;
use serde_json::json;
use std::path::Path;

fn io(path: &Path) -> impl Fn(std::io::Error) -> SimError + '_ {
    move |source| SimError::Io {
        path: path.display().to_string(),
        source,
    }
}

pub(crate) fn register_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT);
    });
}

/// The final measurements of a finished run.
#[derive(Clone, Debug)]
pub struct Final {
    /// Eq. 8 packing density over the bed area.
    pub packing_density: f64,
    /// True solid fraction.
    pub solid_fraction: f64,
    /// Eq. 8 over the bed area's rear and front halves in x (the roller crosses the rear
    /// half first); their mean is `packing_density`. How much two stretches of one pass
    /// differ, against how much whole passes differ between piles, says whether a longer
    /// bed would average the seed-to-seed spread down.
    pub packing_density_by_half: [f64; 2],
    /// The height map.
    pub heightmap: HeightMap,
    /// Mean coordination number in the region of interest over the spreading.
    pub coordination_mean: f64,
    /// Mean mass flow into the bed (kg/s).
    pub mass_flow_kg_s: f64,
    /// Deposition time median and 90th percentile (s).
    pub deposition_s: (f64, f64),
    /// Bodies by class: bed, pile, in flight (no contact), removed.
    pub classes: [usize; 4],
}

impl SpreadRun {
    /// Computes the final measurements.
    pub fn measure(&self) -> Final {
        let l = &self.layout;
        let bodies = self.body_samples();
        let (x0, x1) = (l.bed_x0_m + l.bed_margin_m, l.bed_x1_m - l.bed_margin_m);
        let (w, z0, h, rho_ref) = (l.width_m, self.z_ref_m, l.gap_m, self.scene.reference_density());
        let (rho, phi) = packing(&bodies, x0, x1, w, z0, h, rho_ref);
        let packing_density_by_half = packing_by_half(&bodies, x0, x1, w, z0, h, rho_ref);
        let e = &self.sim.elements;
        let powder = (0..e.len())
            .filter(|&i| e.inv_mass[i] > 0.0 || e.body[i] != NO_BODY)
            .map(|i| (e.pos[i], e.radius[i]));
        let heightmap = HeightMap::build(powder, x0, x1, l.width_m, self.scene.output.heightmap_cell_um * 1e-6);
        // Means over the pass (without the rest after it, `roller.rest_after_ms`).
        let rows = self.pass_rows();
        let coordination_mean = if rows.is_empty() {
            0.0
        } else {
            rows.iter().map(|r| r.coordination).sum::<f64>() / rows.len() as f64
        };
        let duration = rows.last().map(|r| r.time_s).unwrap_or(0.0) - self.spread_start_s;
        let mass_flow = if duration > 0.0 {
            self.flow.crossed_mass_kg / duration
        } else {
            0.0
        };
        // Classes: in flight = no contact with anything and not frozen; else bed (behind the
        // lowest line) or pile (ahead of it).
        let mut touching: Vec<u32> = self.contact_body_pairs().iter().flat_map(|&(a, b)| [a, b]).collect();
        let nw = self.sim.wall_count();
        for i in 0..e.len() {
            if (0..nw).any(|w| e.wall_hist[i * nw + w] != Default::default())
                || self
                    .sim
                    .wall_shape(super::SUBSTRATE)
                    .and_then(|s| s.contact(e.pos[i], e.radius[i], 0.0))
                    .is_some_and(|c| c.overlap > 0.0)
            {
                touching.push(if e.body[i] == NO_BODY {
                    e.tag[i]
                } else {
                    e.tag[self.sim.fibres.first[e.body[i] as usize] as usize]
                });
            }
        }
        touching.sort_unstable();
        touching.dedup();
        let xr = self.roller().centre_x_m;
        let frozen: Vec<u32> = {
            let mut v: Vec<u32> = self.sim.bodies().iter().filter(|b| b.frozen).map(|b| b.key).collect();
            v.sort_unstable();
            v
        };
        let mut classes = [0usize; 4];
        for b in &bodies {
            // Frozen bodies rest on others (their mutual contacts leave the neighbour list).
            let resting = frozen.binary_search(&b.key).is_ok();
            let k = if !resting && touching.binary_search(&b.key).is_err() {
                2
            } else if b.com.x < xr {
                0
            } else {
                1
            };
            classes[k] += 1;
        }
        classes[3] = self.removed.spheres + self.removed.fibres;
        Final {
            packing_density: rho,
            solid_fraction: phi,
            packing_density_by_half,
            heightmap,
            coordination_mean,
            mass_flow_kg_s: mass_flow,
            deposition_s: median_p90(&self.flow.deposition_times_s),
            classes,
        }
    }

    /// The current state as a state file (the bed after the pass, at the end of a run).
    pub fn final_state(&self) -> super::PileState {
        super::PileState::capture(
            &self.sim,
            &self.scene.name,
            self.scene.seed,
            self.generated,
            (self.removed.spheres, self.removed.fibres, self.removed.mass_kg),
            self.removed.rear_mass_kg,
        )
    }

    /// Writes every output file into `dir`.
    pub fn write_outputs(&self, dir: &Path, wall_s: f64) -> Result<Final, SimError> {
        std::fs::create_dir_all(dir.join("plots")).map_err(io(dir))?;
        let fin = self.measure();
        self.write_summary(dir, &fin, wall_s)?;
        // The resolved scene that ran: `run` accepts it back.
        let scene = dir.join("scene.toml");
        std::fs::write(&scene, self.scene.to_toml()).map_err(io(&scene))?;
        self.write_timeseries(dir)?;
        self.write_contacts(dir)?;
        self.write_ux(dir)?;
        heightmap_png(&fin.heightmap, &dir.join("heightmap.png"))?;
        self.plots(&dir.join("plots"))?;
        // The bed after the pass: `render --state` and `export-vtk --state` take it.
        self.final_state().save(&dir.join("final.state"))?;
        Ok(fin)
    }

    fn write_summary(&self, dir: &Path, f: &Final, wall_s: f64) -> Result<(), SimError> {
        let s = &self.scene;
        let e = &self.sim.elements;
        let n_pa12 = (0..e.len())
            .filter(|&i| e.body[i] == NO_BODY && e.inv_mass[i] > 0.0)
            .count();
        let nf = self.sim.fibres.len();
        let (m_pa12, m_cf) = self.body_samples().iter().fold((0.0, 0.0), |(a, b), x| {
            if self.sim.fibres.is_empty() || e.body[self.sim.index_of_tag_readonly(x.key)] == NO_BODY {
                (a + x.mass, b)
            } else {
                (a, b + x.mass)
            }
        });
        // Pull-off / weight of the mean PA12 pair (SPEC §4).
        let sp = self.scene.simulated_species();
        let d_mean = 0.5 * (s.powder.pa12_diameter_min_um + s.powder.pa12_diameter_max_um) * 1e-6;
        let r_star = 0.25 * d_mean;
        let weight =
            sp[0].density_kg_m3 * std::f64::consts::PI / 6.0 * d_mean.powi(3) * s.physics.gravity_m_s2.max(1e-12);
        let pulloff = if s.physics.cohesion {
            1.5 * std::f64::consts::PI * sp[0].work_of_adhesion_j_m2 * r_star
        } else {
            0.0
        };
        let (dep_med, dep_p90) = f.deposition_s;
        let num = |x: f64| if x.is_finite() { json!(x) } else { json!(null) };
        let summary = json!({
            "scene": s.name,
            "pattern": s.roller.pattern,
            "v_mm_s": s.roller.speed_mm_s,
            "rest_after_ms": s.roller.rest_after_ms,
            "pass_end_s": num(self.pass_rows().last().map_or(f64::NAN, |r| r.time_s)),
            "omega_rad_s": s.roller.omega_rad_s,
            "omega_y_rad_s": s.roller_omega_y(),
            "packing_density": f.packing_density,
            "packing_density_by_half": {
                "rear": f.packing_density_by_half[0],
                "front": f.packing_density_by_half[1],
            },
            "solid_fraction": f.solid_fraction,
            "roughness_um": f.heightmap.rms_roughness() * 1e6,
            "empty_fraction": f.heightmap.empty_fraction(),
            "coordination_number_mean": f.coordination_mean,
            "mass_flow_mg_s": f.mass_flow_kg_s * 1e6,
            "deposition_time_ms": num(dep_med * 1e3),
            "deposition_time_p90_ms": num(dep_p90 * 1e3),
            "deposited_bodies": self.flow.deposition_times_s.len(),
            "undeposited_bodies": self.flow.pending(),
            "particles": {"pa12": n_pa12, "fibres": nf, "elements": e.len()},
            "mass_split_pa12": if m_pa12 + m_cf > 0.0 { m_pa12 / (m_pa12 + m_cf) } else { 0.0 },
            "generated": {"pa12": self.generated.0, "fibres": self.generated.1, "mass_mg": self.generated.2 * 1e6},
            "removed_mass_mg": self.removed.mass_kg * 1e6,
            "removed_jammed": {
                "pa12": self.jammed.spheres,
                "fibres": self.jammed.fibres,
                "mass_mg": self.jammed.mass_kg * 1e6,
            },
            "removed_mass_mg_by_end": {
                "rear": self.removed.rear_mass_kg * 1e6,
                "front": (self.removed.mass_kg - self.removed.rear_mass_kg) * 1e6,
            },
            "removed_fraction_rear": if self.generated.2 > 0.0 { self.removed.rear_mass_kg / self.generated.2 } else { 0.0 },
            "command": self.provenance.command,
            "version": env!("CARGO_PKG_VERSION"),
            "sets": self.provenance.sets,
            "from_state": self.provenance.from_state,
            "from_state_sha256": self.provenance.from_state_sha256,
            "resumed": self.provenance.resumed,
            "removed": {"pa12": self.removed.spheres, "fibres": self.removed.fibres},
            "bodies": {"bed": f.classes[0], "pile": f.classes[1], "in_flight": f.classes[2], "removed": f.classes[3]},
            "steps": self.steps,
            "dt_s": self.sim.cfg.dt_s,
            "simulated_time_s": self.sim.time_s,
            "wall_s": wall_s,
            "element_steps_per_s": if wall_s > 0.0 { self.element_steps / wall_s } else { 0.0 },
            "element_steps": self.element_steps,
            "active_element_steps": self.active_element_steps,
            "time_breakdown_s": {
                "neighbour_builds": self.sim.timings.rebuild_s,
                "contact_forces": self.sim.timings.forces_s,
                "integration": self.sim.timings.integrate_s,
                "measurements_and_rest": (wall_s - self.sim.timings.rebuild_s - self.sim.timings.forces_s - self.sim.timings.integrate_s).max(0.0),
                "measurements": self.measure_s,
                "neighbour_builds_count": self.sim.neighbours().builds,
            },
            "seed": s.seed,
            "material_set": s.material_set,
            "substrate": s.substrate.kind,
            "dt_fraction": s.physics.dt_fraction,
            "time_step": s.physics.time_step,
            "stiffness_scale": s.physics.stiffness_scale,
            "work_rule": s.physics.work_rule,
            "modulus_cap_gpa": s.physics.modulus_cap_gpa,
            "fibre_spacing_um": s.powder.fibre_spacing_um,
            "pulloff_to_weight": pulloff / weight,
            "active_region": s.active_region.enabled,
            "width_mm": s.domain.width_mm,
            "length_mm": s.domain.length_mm,
            "warnings": self.warnings,
            "vtk": self.vtk.as_ref().map(|v| json!({
                "frames": v.frames.len(),
                "bytes": v.bytes,
                "bytes_per_element_frame": if v.elements > 0 { v.bytes as f64 / v.elements as f64 } else { 0.0 },
            })),
        });
        let text = serde_json::to_string_pretty(&summary).map_err(|e| SimError::invalid("summary", e.to_string()))?;
        let p = dir.join("summary.json");
        std::fs::write(&p, text).map_err(io(&p))
    }

    fn write_timeseries(&self, dir: &Path) -> Result<(), SimError> {
        let mut t = Table::new(
            "timeseries.csv",
            &[
                "time_ms",
                "roller_x_mm",
                "packing_density",
                "coordination_roi",
                "mass_flow_mg_s",
                "kinetic_energy_j",
                "contacts",
            ],
        )?;
        for r in &self.timeseries {
            let rho = if r.packing_density.is_finite() {
                format!("{:.6}", r.packing_density)
            } else {
                String::new()
            };
            t.row(&[
                format!("{:.6}", r.time_s * 1e3),
                format!("{:.6}", r.roller_x_m * 1e3),
                rho,
                format!("{:.6}", r.coordination),
                format!("{:.6}", r.mass_flow_kg_s * 1e6),
                format!("{:.6e}", r.kinetic_energy_j),
                r.contacts.to_string(),
            ])?;
        }
        t.write(&dir.join("timeseries.csv"))
    }

    fn write_contacts(&self, dir: &Path) -> Result<(), SimError> {
        let mut t = Table::new(
            "contacts.csv",
            &[
                "body_a", "body_b", "ax_um", "ay_um", "az_um", "bx_um", "by_um", "bz_um", "force_n",
            ],
        )?;
        let e = &self.sim.elements;
        let key = |i: usize| {
            if e.body[i] == NO_BODY {
                e.tag[i]
            } else {
                e.tag[self.sim.fibres.first[e.body[i] as usize] as usize]
            }
        };
        let um = |v: f64| format!("{:.4}", v * 1e6);
        for c in self.sim.contact_records() {
            let (a, b) = c.centres;
            t.row(&[
                key(c.elements.0).to_string(),
                key(c.elements.1).to_string(),
                um(a.x),
                um(a.y),
                um(a.z),
                um(b.x),
                um(b.y),
                um(b.z),
                format!("{:.6e}", c.force_n),
            ])?;
        }
        t.write(&dir.join("contacts.csv"))
    }

    fn write_ux(&self, dir: &Path) -> Result<(), SimError> {
        let mut t = Table::new("ux_field.csv", &["x_prime_mm", "z_mm", "ux_mm_s", "samples"])?;
        let b = &self.ux_field;
        for ia in 0..b.n.0 {
            for ib in 0..b.n.1 {
                let (x, z) = b.centre(ia, ib);
                let (m, n) = b.mean(ia, ib);
                if n > 0 {
                    t.row(&[
                        format!("{:.4}", x * 1e3),
                        format!("{:.4}", z * 1e3),
                        format!("{:.4}", m * 1e3),
                        n.to_string(),
                    ])?;
                }
            }
        }
        t.write(&dir.join("ux_field.csv"))
    }

    fn plots(&self, dir: &Path) -> Result<(), SimError> {
        register_fonts();
        // Against the roller's position, as the paper's Fig. 6b–c: patterns and speeds then
        // compare at the same place in the pass (the rows of a rest after it, all at the
        // pass's last position, are in `timeseries.csv` only).
        let rows = self.pass_rows();
        let series =
            |f: &dyn Fn(&super::TimeRow) -> f64| rows.iter().map(|r| (r.roller_x_m * 1e3, f(r))).collect::<Vec<_>>();
        line_plot(
            &dir.join("coordination.png"),
            "Coordination number in the region of interest",
            "roller position x (lowest line, mm)",
            "contacts per body",
            &series(&|r| r.coordination),
        )?;
        line_plot(
            &dir.join("mass_flow.png"),
            "Mass flow into the bed under the roller",
            "roller position x (lowest line, mm)",
            "mass flow (mg/s)",
            &series(&|r| r.mass_flow_kg_s * 1e6),
        )?;
        line_plot(
            &dir.join("packing_density.png"),
            "Packing density of the bed laid so far (Eq. 8)",
            "roller position x (lowest line, mm)",
            "packing density",
            &series(&|r| r.packing_density),
        )?;
        let b = &self.profile;
        let profile: Vec<(f64, f64)> = (0..b.n.0)
            .filter_map(|ia| {
                let (m, n) = b.mean(ia, 0);
                (n > 0).then(|| (b.centre(ia, 0).0 * 1e3, m * 1e3))
            })
            .collect();
        line_plot(
            &dir.join("velocity_profile.png"),
            "u_x in h×h×h boxes along the gap (roller frame)",
            "x' = x − x_roller (mm)",
            "mean u_x (mm/s)",
            &profile,
        )?;
        let _ = ROLLER;
        Ok(())
    }
}

pub(crate) fn plot_err(p: &Path) -> impl Fn(String) -> SimError + '_ {
    move |m| SimError::Io {
        path: p.display().to_string(),
        source: std::io::Error::other(m),
    }
}

/// A line chart with labelled axes, drawn with plotters into an RGB buffer and saved as PNG.
pub fn line_plot(path: &Path, title: &str, x_label: &str, y_label: &str, data: &[(f64, f64)]) -> Result<(), SimError> {
    register_fonts();
    let (w, h) = (800u32, 500u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let fin: Vec<(f64, f64)> = data
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(path)(e.to_string()))?;
        let (mut x0, mut x1, mut y0, mut y1) = (0.0f64, 1.0f64, 0.0f64, 1.0f64);
        if !fin.is_empty() {
            x0 = fin.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
            x1 = fin.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
            y0 = fin.iter().map(|p| p.1).fold(f64::INFINITY, f64::min).min(0.0);
            y1 = fin.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
        }
        if x1 <= x0 {
            x1 = x0 + 1.0;
        }
        if y1 <= y0 {
            y1 = y0 + 1.0;
        }
        let pad = 0.05 * (y1 - y0);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
            .map_err(|e| plot_err(path)(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|e| plot_err(path)(e.to_string()))?;
        chart
            .draw_series(LineSeries::new(fin.iter().copied(), BLUE.stroke_width(2)))
            .map_err(|e| plot_err(path)(e.to_string()))?;
        chart
            .draw_series(fin.iter().map(|&p| Circle::new(p, 2, BLUE.filled())))
            .map_err(|e| plot_err(path)(e.to_string()))?;
        root.present().map_err(|e| plot_err(path)(e.to_string()))?;
    }
    save_rgb(path, w, h, buf)
}

pub(crate) fn save_rgb(path: &Path, w: u32, h: u32, buf: Vec<u8>) -> Result<(), SimError> {
    let img = image::RgbImage::from_raw(w, h, buf).ok_or_else(|| plot_err(path)("buffer size".into()))?;
    img.save(path).map_err(|e| plot_err(path)(e.to_string()))
}

/// The height map as an image coloured by height (µm), with axes in mm and a colour bar.
pub fn heightmap_png(map: &HeightMap, path: &Path) -> Result<(), SimError> {
    heightmaps_png(
        &[("Bed surface height (Fig. 4); grey = no powder".to_owned(), map)],
        path,
    )
}

/// Height maps stacked one above the other on one height scale (µm): each panel with its
/// caption and axes in mm, one colour bar for all (Fig. 4 of the paper).
pub fn heightmaps_png(panels: &[(String, &HeightMap)], path: &Path) -> Result<(), SimError> {
    register_fonts();
    let panel_h = 420u32;
    let (w, h) = (1000u32, panel_h * panels.len().max(1) as u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let full: Vec<f64> = panels
        .iter()
        .flat_map(|(_, m)| m.heights.iter().copied())
        .filter(|v| !v.is_nan())
        .collect();
    let lo = full.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = full.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if full.is_empty() {
        (0.0, 1e-4)
    } else if hi > lo {
        (lo, hi)
    } else {
        (lo, lo + 1e-6)
    };
    let color = |v: f64| {
        let t = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
        let c = crate::render::ColorMap::Turbo.sample(t as f32);
        RGBColor(c[0], c[1], c[2])
    };
    let err = |e: String| plot_err(path)(e);
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let (maps, bar) = root.split_horizontally(880);
        let rows = maps.split_evenly((panels.len().max(1), 1));
        for ((caption, map), area) in panels.iter().zip(rows.iter()) {
            let x0 = map.x0 * 1e3;
            let x1 = (map.x0 + map.nx as f64 * map.cell) * 1e3;
            let y1 = map.ny as f64 * map.cell * 1e3;
            let mut chart = ChartBuilder::on(area)
                .caption(caption, ("sans-serif", 20))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(x0..x1, 0.0..y1)
                .map_err(|e| err(e.to_string()))?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("x (mm)")
                .y_desc("y (mm)")
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(|e| err(e.to_string()))?;
            let cells = (0..map.nx).flat_map(|ix| (0..map.ny).map(move |iy| (ix, iy)));
            chart
                .draw_series(cells.map(|(ix, iy)| {
                    let v = map.heights[ix * map.ny + iy];
                    let c = if v.is_nan() { RGBColor(190, 190, 190) } else { color(v) };
                    let a = (x0 + ix as f64 * map.cell * 1e3, iy as f64 * map.cell * 1e3);
                    let b = (a.0 + map.cell * 1e3, a.1 + map.cell * 1e3);
                    Rectangle::new([a, b], c.filled())
                }))
                .map_err(|e| err(e.to_string()))?;
        }
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(40)
            .margin_bottom(50)
            .margin_right(50)
            .y_label_area_size(0)
            .right_y_label_area_size(45)
            .caption("µm", ("sans-serif", 16))
            .build_cartesian_2d(0.0..1.0, lo * 1e6..hi * 1e6)
            .map_err(|e| err(e.to_string()))?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| err(e.to_string()))?;
        let steps = 100;
        cb.draw_series((0..steps).map(|k| {
            let a = lo + (hi - lo) * k as f64 / steps as f64;
            let b = lo + (hi - lo) * (k + 1) as f64 / steps as f64;
            Rectangle::new([(0.0, a * 1e6), (1.0, b * 1e6)], color(0.5 * (a + b)).filled())
        }))
        .map_err(|e| err(e.to_string()))?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    save_rgb(path, w, h, buf)
}
