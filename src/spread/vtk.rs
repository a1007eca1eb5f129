//! ParaView output: VTK XML PolyData (`.vtp`) with raw binary appended data, and one
//! `.pvd` collection per stream so that ParaView opens a pass as a time series.
//!
//! A small writer of our own rather than `vtkio`: the files need PolyData with vertices,
//! lines and polygons, point and cell arrays and appended raw data — about 150 lines here —
//! and `vtkio` would add a crate tree (nom, quick-xml, …) to the build for that. What is
//! written is checked by VTK's own XML reader in `tests/vtk.rs`.
//!
//! Streams of a frame (k = frame number, 5 digits):
//! - `particles_k.vtp`: every element as a point (a vertex cell each): radius, species (0
//!   PA12, 1 CF), body id, velocity, angular velocity, speed, frozen flag, coordination
//!   number of its body;
//! - `fibres_k.vtp`: each fibre as a polyline through its element centres (the body's axis,
//!   one cell per fibre, with its diameter and body id): ParaView's Tube filter with
//!   "vary radius off" and the diameter gives the fibre's shape without the elements;
//! - `contacts_k.vtp`: one line per contact between element centres (j's periodic image
//!   nearest i): |F|, F_n and F_t as vectors (on the first element), overlap;
//! - `roller_k.vtp`: the roller's surface over the periodic width, body-fixed quads with a
//!   `stripe` array alternating every 30°, so that its rotation shows;
//! - `substrate.vtp`: the build plate, once.

use super::{SpreadRun, ROLLER};
use crate::error::SimError;
use crate::particles::NO_BODY;
use crate::walls::WallShape;
use glam::DVec3;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The values of one data array.
#[derive(Clone, Debug)]
pub enum Values {
    /// Float64 values.
    F64(Vec<f64>),
    /// Int32 values.
    I32(Vec<i32>),
    /// UInt8 values.
    U8(Vec<u8>),
}

impl Values {
    fn vtk_type(&self) -> &'static str {
        match self {
            Values::F64(_) => "Float64",
            Values::I32(_) => "Int32",
            Values::U8(_) => "UInt8",
        }
    }

    fn len(&self) -> usize {
        match self {
            Values::F64(v) => v.len(),
            Values::I32(v) => v.len(),
            Values::U8(v) => v.len(),
        }
    }

    fn bytes(&self) -> Vec<u8> {
        match self {
            Values::F64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::I32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::U8(v) => v.clone(),
        }
    }
}

/// A named array with `components` values per point or cell.
#[derive(Clone, Debug)]
pub struct Array {
    /// Its name in ParaView.
    pub name: String,
    /// Components per tuple (1 scalar, 3 vector).
    pub components: usize,
    /// The values, tuple after tuple.
    pub values: Values,
}

impl Array {
    /// A scalar Float64 array.
    pub fn scalars(name: &str, v: Vec<f64>) -> Array {
        Array {
            name: name.into(),
            components: 1,
            values: Values::F64(v),
        }
    }

    /// A 3-vector Float64 array.
    pub fn vectors(name: &str, v: &[DVec3]) -> Array {
        Array {
            name: name.into(),
            components: 3,
            values: Values::F64(v.iter().flat_map(|p| p.to_array()).collect()),
        }
    }

    /// A scalar Int32 array.
    pub fn ints(name: &str, v: Vec<i32>) -> Array {
        Array {
            name: name.into(),
            components: 1,
            values: Values::I32(v),
        }
    }
}

/// One kind of cell of a PolyData piece.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CellKind {
    /// Vertices (one point each).
    Verts,
    /// Polylines.
    Lines,
    /// Polygons.
    Polys,
}

/// A PolyData piece: points, cells of one kind, point and cell arrays.
#[derive(Clone, Debug)]
pub struct PolyData {
    /// Point coordinates (m).
    pub points: Vec<DVec3>,
    /// The cells' kind.
    pub kind: CellKind,
    /// Each cell's point indices.
    pub cells: Vec<Vec<u32>>,
    /// Arrays with a tuple per point.
    pub point_data: Vec<Array>,
    /// Arrays with a tuple per cell.
    pub cell_data: Vec<Array>,
}

impl PolyData {
    /// Serialises to a `.vtp` file's bytes (XML header, appended raw data, UInt64 block
    /// headers, little-endian).
    pub fn to_bytes(&self) -> Result<Vec<u8>, String> {
        let mut blocks: Vec<Vec<u8>> = Vec::new();
        let mut xml = String::new();
        let mut offset = 0usize;
        let mut array = |xml: &mut String, name: &str, ty: &str, comps: usize, bytes: Vec<u8>| {
            let _ = writeln!(
                xml,
                r#"        <DataArray type="{ty}" Name="{name}" NumberOfComponents="{comps}" format="appended" offset="{offset}"/>"#
            );
            offset += 8 + bytes.len();
            blocks.push(bytes);
        };
        let check = |a: &Array, n: usize, what: &str| {
            if a.values.len() == a.components * n {
                Ok(())
            } else {
                Err(format!(
                    "array {} has {} values for {n} {what} × {}",
                    a.name,
                    a.values.len(),
                    a.components
                ))
            }
        };
        let (np, nc) = (self.points.len(), self.cells.len());
        let count = |k: CellKind| if self.kind == k { nc } else { 0 };
        let _ = writeln!(
            xml,
            r#"<?xml version="1.0"?>
<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">
  <PolyData>
    <Piece NumberOfPoints="{np}" NumberOfVerts="{}" NumberOfLines="{}" NumberOfStrips="0" NumberOfPolys="{}">"#,
            count(CellKind::Verts),
            count(CellKind::Lines),
            count(CellKind::Polys)
        );
        for (tag, arrays, n, what) in [
            ("PointData", &self.point_data, np, "points"),
            ("CellData", &self.cell_data, nc, "cells"),
        ] {
            let _ = writeln!(xml, "      <{tag}>");
            for a in arrays {
                check(a, n, what)?;
                array(&mut xml, &a.name, a.values.vtk_type(), a.components, a.values.bytes());
            }
            let _ = writeln!(xml, "      </{tag}>");
        }
        let _ = writeln!(xml, "      <Points>");
        let pts: Vec<u8> = self
            .points
            .iter()
            .flat_map(|p| p.to_array())
            .flat_map(f64::to_le_bytes)
            .collect();
        array(&mut xml, "Points", "Float64", 3, pts);
        let _ = writeln!(xml, "      </Points>");
        for k in [CellKind::Verts, CellKind::Lines, CellKind::Polys] {
            let tag = match k {
                CellKind::Verts => "Verts",
                CellKind::Lines => "Lines",
                CellKind::Polys => "Polys",
            };
            let _ = writeln!(xml, "      <{tag}>");
            let (mut conn, mut offs) = (Vec::new(), Vec::new());
            if self.kind == k {
                let mut end = 0i64;
                for c in &self.cells {
                    if let Some(&bad) = c.iter().find(|&&p| p as usize >= np) {
                        return Err(format!("cell point {bad} is past the {np} points"));
                    }
                    conn.extend(c.iter().map(|&p| i64::from(p)));
                    end += c.len() as i64;
                    offs.push(end);
                }
            }
            let le = |v: Vec<i64>| v.into_iter().flat_map(i64::to_le_bytes).collect::<Vec<u8>>();
            array(&mut xml, "connectivity", "Int64", 1, le(conn));
            array(&mut xml, "offsets", "Int64", 1, le(offs));
            let _ = writeln!(xml, "      </{tag}>");
        }
        let _ = write!(
            xml,
            "    </Piece>\n  </PolyData>\n  <AppendedData encoding=\"raw\">\n   _"
        );
        let mut out = xml.into_bytes();
        for b in blocks {
            out.extend_from_slice(&(b.len() as u64).to_le_bytes());
            out.extend_from_slice(&b);
        }
        out.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
        Ok(out)
    }

    /// Writes the file (through a temporary name and a rename); returns its size in bytes.
    pub fn write(&self, path: &Path) -> Result<u64, SimError> {
        let bytes = self
            .to_bytes()
            .map_err(|m| SimError::invalid(path.display().to_string(), m))?;
        write_atomic(path, &bytes)?;
        Ok(bytes.len() as u64)
    }
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> SimError + '_ {
    move |source| SimError::Io {
        path: path.display().to_string(),
        source,
    }
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SimError> {
    let tmp = path.with_extension("partial");
    std::fs::write(&tmp, bytes).map_err(io_err(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io_err(path))
}

/// A `.pvd` collection: (simulated time s, file name relative to the collection).
pub fn pvd(entries: &[(f64, String)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (t, file) in entries {
        let _ = writeln!(s, r#"    <DataSet timestep="{t:e}" group="" part="0" file="{file}"/>"#);
    }
    s + "  </Collection>\n</VTKFile>\n"
}

/// The streams of a frame, in `.pvd` order.
pub const STREAMS: [&str; 4] = ["particles", "fibres", "contacts", "roller"];

impl SpreadRun {
    /// The frame's PolyData: particles, fibres, contacts and roller (see the module notes).
    pub fn vtk_frame(&self) -> [PolyData; 4] {
        let e = &self.sim.elements;
        let n = e.len();
        let body_of = |i: usize| {
            if e.body[i] == NO_BODY {
                e.tag[i]
            } else {
                e.tag[self.sim.fibres.first[e.body[i] as usize] as usize]
            }
        };
        let records = self.sim.contact_records();
        // Coordination of each body: distinct partner bodies.
        let mut pairs: Vec<(u32, u32)> = records
            .iter()
            .map(|c| (body_of(c.elements.0), body_of(c.elements.1)))
            .filter(|(a, b)| a != b)
            .map(|(a, b)| (a.min(b), a.max(b)))
            .collect();
        pairs.sort_unstable();
        pairs.dedup();
        let mut z = vec![0i32; self.sim.next_tag() as usize];
        for &(a, b) in &pairs {
            z[a as usize] += 1;
            z[b as usize] += 1;
        }
        let particles = PolyData {
            points: e.pos.clone(),
            kind: CellKind::Verts,
            cells: (0..n as u32).map(|i| vec![i]).collect(),
            point_data: vec![
                Array::scalars("radius", e.radius.clone()),
                Array::ints("species", e.material.iter().map(|&m| i32::from(m)).collect()),
                Array::ints("body_id", (0..n).map(|i| body_of(i) as i32).collect()),
                Array::vectors("velocity", &e.vel),
                Array::vectors("angular_velocity", &e.omega),
                Array::scalars("speed", e.vel.iter().map(|v| v.length()).collect()),
                Array {
                    name: "frozen".into(),
                    components: 1,
                    values: Values::U8(
                        (0..n)
                            .map(|i| u8::from(e.frozen[i] || (e.inv_mass[i] == 0.0 && e.body[i] == NO_BODY)))
                            .collect(),
                    ),
                },
                Array::ints("coordination", (0..n).map(|i| z[body_of(i) as usize]).collect()),
            ],
            cell_data: vec![],
        };
        let f = &self.sim.fibres;
        let mut fibres = PolyData {
            points: Vec::new(),
            kind: CellKind::Lines,
            cells: Vec::new(),
            point_data: vec![],
            cell_data: vec![],
        };
        let (mut diameter, mut ids) = (Vec::new(), Vec::new());
        for b in 0..f.len() {
            let first = f.first[b] as usize;
            let start = fibres.points.len() as u32;
            let count = f.count[b];
            fibres.points.extend((first..first + count as usize).map(|i| e.pos[i]));
            fibres.cells.push((start..start + count).collect());
            diameter.push(2.0 * e.radius[first]);
            ids.push(e.tag[first] as i32);
        }
        fibres.cell_data = vec![Array::scalars("diameter", diameter), Array::ints("body_id", ids)];
        let mut contacts = PolyData {
            points: Vec::with_capacity(2 * records.len()),
            kind: CellKind::Lines,
            cells: Vec::with_capacity(records.len()),
            point_data: vec![],
            cell_data: vec![],
        };
        let (mut mag, mut fnv, mut ftv, mut overlap) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for c in &records {
            let k = contacts.points.len() as u32;
            contacts.points.push(c.centres.0);
            contacts.points.push(c.centres.1);
            contacts.cells.push(vec![k, k + 1]);
            let normal = c.force.dot(c.normal) * c.normal;
            mag.push(c.force_n);
            fnv.push(normal);
            ftv.push(c.force - normal);
            overlap.push(c.overlap_m);
        }
        contacts.cell_data = vec![
            Array::scalars("force_magnitude", mag),
            Array::vectors("normal_force", &fnv),
            Array::vectors("tangential_force", &ftv),
            Array::scalars("overlap", overlap),
        ];
        [particles, fibres, contacts, self.vtk_roller()]
    }

    /// The roller's surface over the periodic width as body-fixed quads (5° each).
    fn vtk_roller(&self) -> PolyData {
        let width = self.layout.width_m;
        let mut d = PolyData {
            points: Vec::new(),
            kind: CellKind::Polys,
            cells: Vec::new(),
            point_data: vec![],
            cell_data: vec![],
        };
        let Some(WallShape::Roller(r)) = self.sim.wall_shape(ROLLER) else {
            return d;
        };
        let n = 72u32;
        for k in 0..n {
            // Body angle φ; rotated by α about +y it is seen at θ = φ − α.
            let theta = std::f64::consts::TAU * f64::from(k) / f64::from(n) - r.angle_rad;
            let (s, c) = theta.sin_cos();
            let p = DVec3::new(r.centre_x_m + r.radius_m * c, 0.0, r.centre_z_m + r.radius_m * s);
            d.points.push(p);
            d.points.push(p + DVec3::new(0.0, width, 0.0));
        }
        let mut stripe = Vec::new();
        for k in 0..n {
            let k1 = (k + 1) % n;
            d.cells.push(vec![2 * k, 2 * k1, 2 * k1 + 1, 2 * k + 1]);
            stripe.push(((k / 6) % 2) as i32);
        }
        d.cell_data = vec![Array::ints("stripe", stripe)];
        d
    }

    /// The build plate (z = 0) over the domain's length and width, one quad.
    pub fn vtk_substrate(&self) -> PolyData {
        let (l, w) = (self.layout.length_m, self.layout.width_m);
        PolyData {
            points: vec![
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(l, 0.0, 0.0),
                DVec3::new(l, w, 0.0),
                DVec3::new(0.0, w, 0.0),
            ],
            kind: CellKind::Polys,
            cells: vec![vec![0, 1, 2, 3]],
            point_data: vec![],
            cell_data: vec![],
        }
    }
}

/// A VTK time series being written: frames every `interval_s` of simulated time into
/// `dir`, the `.pvd` collections rewritten after each frame (so a killed run leaves a
/// readable series).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct VtkSeries {
    /// Directory of the `.vtp` files; the `.pvd` files go to its parent.
    pub dir: PathBuf,
    /// Time between frames (s).
    pub interval_s: f64,
    /// Simulated time of the next frame (s).
    pub next_s: f64,
    /// Frames written: (simulated time, frame number).
    pub frames: Vec<f64>,
    /// Bytes written so far.
    pub bytes: u64,
    /// Elements written so far (summed over frames).
    pub elements: u64,
}

impl VtkSeries {
    /// A series into `dir` (created, with `substrate.vtp` written at the first frame).
    pub fn new(dir: PathBuf, interval_s: f64) -> Result<VtkSeries, SimError> {
        if !(interval_s.is_finite() && interval_s > 0.0) {
            return Err(SimError::invalid(
                "--vtk-interval-ms",
                format!("{} must be a finite number of ms > 0", interval_s * 1e3),
            ));
        }
        std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
        Ok(VtkSeries {
            dir,
            interval_s,
            next_s: f64::NEG_INFINITY,
            frames: Vec::new(),
            bytes: 0,
            elements: 0,
        })
    }

    /// Writes a frame of `run` if one is due (or `force`), and the collections.
    pub fn offer(&mut self, run: &mut SpreadRun, force: bool) -> Result<(), SimError> {
        let t = run.sim.time_s;
        if !force && t < self.next_s {
            return Ok(());
        }
        if self.frames.last() == Some(&t) {
            return Ok(());
        }
        if !run.sim.lists_current() {
            // A freeze, wake or removal left the lists stale, and the contacts are read
            // from them: rebuilt here as the next step would (no forces), the run unchanged.
            run.sim.prepare()?;
        }
        if self.frames.is_empty() {
            self.bytes += run.vtk_substrate().write(&self.dir.join("substrate.vtp"))?;
        }
        let k = self.frames.len();
        for (name, data) in STREAMS.iter().zip(run.vtk_frame()) {
            self.bytes += data.write(&self.dir.join(format!("{name}_{k:05}.vtp")))?;
        }
        self.elements += run.sim.elements.len() as u64;
        self.frames.push(t);
        self.next_s = t + self.interval_s;
        let sub = self
            .dir
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let parent = self.dir.parent().unwrap_or(Path::new("."));
        for name in STREAMS {
            let entries: Vec<(f64, String)> = self
                .frames
                .iter()
                .enumerate()
                .map(|(k, &t)| (t, format!("{sub}/{name}_{k:05}.vtp")))
                .collect();
            write_atomic(&parent.join(format!("{name}.pvd")), pvd(&entries).as_bytes())?;
        }
        Ok(())
    }
}

/// Writes one state's streams (`export-vtk`): `DIR/vtk/*_00000.vtp`, `substrate.vtp` and the
/// collections; returns the bytes written.
pub fn export_state(run: &mut SpreadRun, out: &Path) -> Result<u64, SimError> {
    let mut s = VtkSeries::new(out.join("vtk"), 1.0)?;
    s.offer(run, true)?;
    Ok(s.bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn appended_blocks_sit_at_their_offsets() {
        let d = PolyData {
            points: vec![DVec3::new(1.0, 2.0, 3.0), DVec3::new(4.0, 5.0, 6.0)],
            kind: CellKind::Lines,
            cells: vec![vec![0, 1]],
            point_data: vec![Array::scalars("r", vec![0.5, 0.25])],
            cell_data: vec![Array::ints("id", vec![7])],
        };
        let b = d.to_bytes().expect("bytes");
        let start = b.windows(3).position(|w| w == b"  _").expect("marker") + 3;
        let text = String::from_utf8_lossy(&b[..start]).into_owned();
        // Each offset points at a UInt64 size and the array's bytes.
        let offsets: Vec<usize> = text
            .split("offset=\"")
            .skip(1)
            .map(|s| s[..s.find('"').expect("quote")].parse().expect("number"))
            .collect();
        assert_eq!(offsets.len(), 2 + 1 + 6);
        let block = |k: usize| {
            let o = start + offsets[k];
            let n = u64::from_le_bytes(b[o..o + 8].try_into().expect("8")) as usize;
            &b[o + 8..o + 8 + n]
        };
        assert_eq!(block(0), [0.5f64.to_le_bytes(), 0.25f64.to_le_bytes()].concat());
        assert_eq!(block(1), 7i32.to_le_bytes());
        assert_eq!(&block(2)[24..32], 4.0f64.to_le_bytes());
        // Lines: connectivity 0 1, offsets 2.
        assert_eq!(block(5), [0i64.to_le_bytes(), 1i64.to_le_bytes()].concat());
        assert_eq!(block(6), 2i64.to_le_bytes());
        assert!(b.ends_with(b"</VTKFile>\n"));
        let bad = PolyData {
            cells: vec![vec![0, 2]],
            ..d.clone()
        };
        assert!(bad.to_bytes().unwrap_err().contains("past the 2 points"));
        let short = PolyData {
            point_data: vec![Array::scalars("r", vec![0.5])],
            ..d
        };
        assert!(short.to_bytes().unwrap_err().contains("array r"));
    }

    #[test]
    fn collections_list_every_frame() {
        let s = pvd(&[(0.0, "vtk/a_00000.vtp".into()), (1e-3, "vtk/a_00001.vtp".into())]);
        assert!(
            s.contains(r#"timestep="1e-3" group="" part="0" file="vtk/a_00001.vtp""#),
            "{s}"
        );
        assert_eq!(s.matches("<DataSet").count(), 2);
    }
}
