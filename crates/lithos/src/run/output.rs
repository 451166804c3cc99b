//! What a particle run leaves in its output folder: VTU snapshots and .pvd series,
//! history.csv, bond_breaks.csv, summary.json.

use crate::dem::contact::{PairEvent, PairGeometry};
use crate::dem::particles::Motion;
use crate::io::atomic_write;
use crate::io::vtu::{
    write_pvd, write_pvd_parts, write_vtu, ArrayValues, DataArray, Grid, VTK_LINE, VTK_POLYGON,
    VTK_TRIANGLE, VTK_VERTEX,
};
use crate::math::{Dim, Vector};
use crate::specimen::metrics::Region;
use crate::world::World;
use std::io;
use std::path::{Path, PathBuf};

/// What of an `Output` evolves: the series written so far, the history rows and the
/// snapshot counter (the header and folder come from the case).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct OutputState {
    particles_pvd: Vec<(f64, String)>,
    bonds_pvd: Vec<(f64, String)>,
    history: Vec<Vec<f64>>,
    snapshot: usize,
    mesh_pvd: Vec<(f64, String)>,
    all_pvd: Vec<(f64, u32, String)>,
    tools_pvd: Vec<(f64, String)>,
    tool_marks: Vec<ToolMark>,
}

/// A tool's running integrals at the last history row: the next row's force is their
/// change over the interval (the interval's mean, what a load cell averaging over it reads).
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
struct ToolMark {
    time: f64,
    impulse: [f64; 3],
    angular_impulse: [f64; 3],
}

pub struct Output {
    pub dir: PathBuf,
    pub write_bonds: bool,
    /// Write the VTU series (`[output] vtu`).
    pub vtu: bool,
    particles_pvd: Vec<(f64, String)>,
    bonds_pvd: Vec<(f64, String)>,
    pub history_header: Vec<String>,
    pub history: Vec<Vec<f64>>,
    /// `history`'s rows as history.csv writes them, formatted once when recorded (the file
    /// is rewritten at every snapshot: formatting every row again each time was half of a
    /// small laboratory test's instructions).
    history_lines: Vec<String>,
    snapshot: usize,
    mesh_pvd: Vec<(f64, String)>,
    /// Everything, as parts of one series: particles 0, bonds 1, mesh 2, averaged stress
    /// 3, tools 4.
    all_pvd: Vec<(f64, u32, String)>,
    tools_pvd: Vec<(f64, String)>,
    tool_marks: Vec<ToolMark>,
}

/// One history row as history.csv holds it.
fn csv_line(row: &[f64]) -> String {
    let mut line = String::new();
    crate::io::push_csv_row(&mut line, row);
    line
}

impl Output {
    pub fn new<D: Dim>(
        dir: &Path,
        world: &World<D>,
        write_bonds: bool,
        vtu: bool,
    ) -> io::Result<Self> {
        if crate::io::writes_files() {
            std::fs::create_dir_all(if vtu {
                dir.join("vtk")
            } else {
                dir.to_path_buf()
            })?;
        }
        let mut h: Vec<String> = [
            "time",
            "step",
            "kinetic_translational",
            "kinetic_rotational",
            "bond_elastic",
            "contact_elastic",
            "work_body_forces",
            "work_walls",
            "work_prescribed",
            "dissipated_damping",
            "dissipated_friction",
            "released_breakage",
            "energy_balance_error",
            "energy_balance_residual",
            "bonds_broken",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let comps = ["x", "y", "z"];
        if let Some(fe) = &world.fem {
            for name in [
                "fe_kinetic",
                "fe_strain",
                "fe_work",
                "fe_dissipated_damping",
            ] {
                h.push(name.to_string());
            }
            for (name, _) in &fe.reaction_groups {
                h.push(format!("reaction_{name}"));
            }
            if world.coupling.is_some() {
                h.push("coupling_elastic".into());
                for c in comps.iter().take(D::D) {
                    h.push(format!("coupling_force_{c}"));
                }
            }
            for (name, _) in &fe.probes {
                for q in ["u", "v"] {
                    for c in comps.iter().take(D::D) {
                        h.push(format!("probe_{name}_{q}{c}"));
                    }
                }
            }
        }
        for w in &world.walls {
            for c in comps.iter().take(D::D) {
                h.push(format!("wall_{}_force_{c}", w.name));
            }
            for c in comps.iter().take(D::D) {
                h.push(format!("wall_{}_displacement_{c}", w.name));
            }
            h.push(format!("wall_{}_position", w.name));
        }
        for t in &world.tools {
            // the force the particles exert on the tool, its interval mean
            for c in comps.iter().take(D::D) {
                h.push(format!("tool_{}_force_{c}", t.name));
            }
            h.push(format!("tool_{}_cutting_force", t.name));
            h.push(format!("tool_{}_normal_force", t.name));
            if D::D == 3 {
                h.push(format!("tool_{}_side_force", t.name));
            }
            for c in comps.iter().skip(3 - D::DR) {
                h.push(format!("tool_{}_moment_{c}", t.name));
            }
            h.push(format!("tool_{}_work", t.name));
            h.push(format!("tool_{}_travel", t.name));
            for c in comps.iter().take(D::D) {
                h.push(format!("tool_{}_tip_{c}", t.name));
            }
            h.push(format!("tool_{}_angle", t.name));
        }
        if !world.tools.is_empty() {
            h.push("work_tools".into());
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            write_bonds: write_bonds && !world.bonds.is_empty(),
            vtu,
            particles_pvd: vec![],
            bonds_pvd: vec![],
            history_header: h,
            history: vec![],
            history_lines: vec![],
            snapshot: 0,
            mesh_pvd: vec![],
            all_pvd: vec![],
            tools_pvd: vec![],
            tool_marks: world
                .tools
                .iter()
                .map(|t| ToolMark {
                    time: world.time,
                    impulse: t.state.impulse.to3(),
                    angular_impulse: t.state.angular_impulse.to3(),
                })
                .collect(),
        })
    }

    /// A copy of the evolving part.
    pub fn state(&self) -> OutputState {
        OutputState {
            particles_pvd: self.particles_pvd.clone(),
            bonds_pvd: self.bonds_pvd.clone(),
            history: self.history.clone(),
            snapshot: self.snapshot,
            mesh_pvd: self.mesh_pvd.clone(),
            all_pvd: self.all_pvd.clone(),
            tools_pvd: self.tools_pvd.clone(),
            tool_marks: self.tool_marks.clone(),
        }
    }

    /// Continues the series of a saved state: the snapshots after it are written again
    /// under the same names, the history and series files rewritten whole.
    pub fn restore(&mut self, s: OutputState) {
        self.particles_pvd = s.particles_pvd;
        self.bonds_pvd = s.bonds_pvd;
        self.history = s.history;
        self.history_lines = self.history.iter().map(|r| csv_line(r)).collect();
        self.snapshot = s.snapshot;
        self.mesh_pvd = s.mesh_pvd;
        self.all_pvd = s.all_pvd;
        self.tools_pvd = s.tools_pvd;
        self.tool_marks = s.tool_marks;
    }

    /// A history row for the energy level just completed (time t^n = time - dt).
    pub fn record_history<D: Dim>(&mut self, w: &World<D>) {
        let e = &w.energy.level;
        let t_level = if w.steps > 0 { w.time - w.dt } else { w.time };
        let mut row = vec![
            t_level,
            w.steps.saturating_sub(1) as f64,
            e.kinetic_translational,
            e.kinetic_rotational,
            e.bond_elastic,
            e.contact_elastic,
            e.work_body_forces,
            e.work_walls,
            e.work_prescribed,
            e.dissipated_damping,
            e.dissipated_friction,
            e.released_breakage,
            w.energy.balance_error(),
            w.energy.residual(),
            w.bonds_broken() as f64,
        ];
        if let Some(fe) = &w.fem {
            row.extend([
                e.fe_kinetic,
                e.fe_strain,
                e.fe_work,
                e.fe_dissipated_damping,
            ]);
            row.extend(fe.reactions().iter().map(|r| r.1));
            // (collective in a split run: every rank records the same rows)
            if let Some(f) = w.total_coupling_force() {
                row.push(e.coupling_elastic);
                row.extend_from_slice(&f.to3()[..D::D]);
            }
            for (_, a) in &fe.probes {
                row.extend_from_slice(&fe.solid.u[*a as usize].to3()[..D::D]);
                row.extend_from_slice(&fe.solid.v[*a as usize].to3()[..D::D]);
            }
        }
        for wall in &w.walls {
            // force the particles exert on the wall (the reaction)
            row.extend_from_slice(&(-wall.force_on_particles).to3()[..D::D]);
            row.extend_from_slice(&wall.displacement.to3()[..D::D]);
            // signed distance of the plane from the origin along its normal
            row.push(wall.point.dot(wall.normal));
        }
        // the tools' impulse is summed at the end of each step, through level n = steps - 1
        for (t, mark) in w.tools.iter().zip(self.tool_marks.iter_mut()) {
            let s = &t.state;
            let (imp, ang) = (s.impulse.to3(), s.angular_impulse.to3());
            let span = w.time - mark.time;
            let mean = |now: [f64; 3], then: [f64; 3], fallback: [f64; 3]| -> [f64; 3] {
                if span > 0.0 {
                    [0, 1, 2].map(|k| (now[k] - then[k]) / span)
                } else {
                    fallback
                }
            };
            let force = mean(imp, mark.impulse, (-s.force_on_particles).to3());
            let moment = mean(ang, mark.angular_impulse, (-s.moment_on_particles).to3());
            row.extend_from_slice(&force[..D::D]);
            let comps = t.force_components(D::v_from(&force[..D::D]));
            row.extend_from_slice(&comps[..D::D]);
            row.extend_from_slice(&moment[3 - D::DR..]);
            row.push(s.work);
            row.push(s.travel);
            row.extend_from_slice(&t.tip_position().to3()[..D::D]);
            row.push(s.angle);
            *mark = ToolMark {
                time: w.time,
                impulse: imp,
                angular_impulse: ang,
            };
        }
        if !w.tools.is_empty() {
            row.push(e.work_tools);
        }
        self.history_lines.push(csv_line(&row));
        self.history.push(row);
    }

    /// `energy.png`: kinetic, elastic, external work and dissipated energy over time.
    pub fn plot_energy(&self) -> Result<(), crate::io::plot::PlotError> {
        if self.history.len() < 2 {
            return Ok(());
        }
        let col = |name: &str| self.history_header.iter().position(|h| h == name);
        let sum = |names: &[&str]| -> Vec<(f64, f64)> {
            let cols: Vec<usize> = names.iter().filter_map(|n| col(n)).collect();
            self.history
                .iter()
                .map(|r| (r[0], cols.iter().map(|&c| r[c]).sum()))
                .collect()
        };
        let curves = [
            crate::io::plot::Curve {
                label: "kinetic",
                points: sum(&["kinetic_translational", "kinetic_rotational", "fe_kinetic"]),
            },
            crate::io::plot::Curve {
                label: "elastic",
                points: sum(&["bond_elastic", "contact_elastic", "fe_strain"]),
            },
            crate::io::plot::Curve {
                label: "external work",
                points: sum(&[
                    "work_body_forces",
                    "work_walls",
                    "work_tools",
                    "work_prescribed",
                    "fe_work",
                ]),
            },
            crate::io::plot::Curve {
                label: "dissipated and released",
                points: sum(&[
                    "dissipated_damping",
                    "dissipated_friction",
                    "released_breakage",
                    "fe_dissipated_damping",
                ]),
            },
        ];
        crate::io::plot::line_plot(
            &self.dir.join("energy.png"),
            "energy",
            "time (s)",
            "energy (J; 2D: J/m)",
            &curves,
        )
    }

    /// Drops every other history row (the first kept), for a run whose length was not known
    /// beforehand: it records at a fixed interval, and doubles the interval each time the
    /// rows reach twice the number asked for.
    pub fn thin_history(&mut self) {
        fn every_other<T>(v: &mut Vec<T>) {
            let mut k = 0;
            v.retain(|_| {
                k += 1;
                k % 2 == 1
            });
        }
        every_other(&mut self.history);
        every_other(&mut self.history_lines);
    }

    pub fn write_history(&self) -> io::Result<()> {
        if self.history.is_empty() {
            return Ok(());
        }
        crate::io::write_csv_text(
            &self.dir.join("history.csv"),
            &self.history_header,
            &self.history_lines,
        )
    }

    pub fn write_breaks<D: Dim>(&self, w: &World<D>) -> io::Result<()> {
        if w.breaks.is_empty() {
            return Ok(());
        }
        let comps = ["x", "y", "z"];
        let mut s = String::from("time,step,id_i,id_j");
        for c in comps.iter().take(D::D) {
            s.push_str(&format!(",{c}"));
        }
        for c in comps.iter().take(D::D) {
            s.push_str(&format!(",n{c}"));
        }
        s.push_str(",mode,normal_force,tangential_force,released_energy\n");
        for b in &w.breaks {
            s.push_str(&format!(
                "{:.10e},{},{},{}",
                b.time, b.step, b.gid_i, b.gid_j
            ));
            for c in &b.position.to3()[..D::D] {
                s.push_str(&format!(",{c:.10e}"));
            }
            for c in &b.normal.to3()[..D::D] {
                s.push_str(&format!(",{c:.6e}"));
            }
            let mode = if b.mode == PairEvent::BrokeTension {
                "tension"
            } else {
                "shear"
            };
            s.push_str(&format!(
                ",{mode},{:.10e},{:.10e},{:.10e}\n",
                b.fn_tension, b.ft, b.released
            ));
        }
        atomic_write(&self.dir.join("bond_breaks.csv"), s.as_bytes())
    }

    /// Writes a VTU snapshot of the particles (and bonds, and the mesh) and updates the .pvd
    /// series.
    /// The times of the frames still in the series, in order.
    fn frame_times(&self) -> Vec<f64> {
        let mut times: Vec<f64> = self.all_pvd.iter().map(|e| e.0).collect();
        times.dedup();
        times
    }

    /// Frames written so far.
    pub fn frames(&self) -> usize {
        self.frame_times().len()
    }

    /// Drops every other frame of the series, the first kept and any at a time in `keep`,
    /// deleting their files and rewriting the .pvd files: with `frames`, the way a run whose
    /// length is not known beforehand spreads `[output] snapshots` over itself (it writes at
    /// a fixed interval and doubles it each time the frames reach twice the number asked).
    pub fn thin_snapshots(&mut self, keep: &[f64]) -> io::Result<()> {
        let dropped: Vec<f64> = self
            .frame_times()
            .iter()
            .enumerate()
            .filter(|(k, t)| k % 2 == 1 && !keep.contains(t))
            .map(|(_, t)| *t)
            .collect();
        let gone = |t: &f64| dropped.contains(t);
        for (t, name) in self
            .particles_pvd
            .iter()
            .chain(&self.bonds_pvd)
            .chain(&self.mesh_pvd)
            .chain(&self.tools_pvd)
        {
            if gone(t) && crate::io::writes_files() {
                std::fs::remove_file(self.dir.join(name))?;
            }
        }
        self.tools_pvd.retain(|(t, _)| !gone(t));
        self.particles_pvd.retain(|(t, _)| !gone(t));
        self.bonds_pvd.retain(|(t, _)| !gone(t));
        self.mesh_pvd.retain(|(t, _)| !gone(t));
        self.all_pvd.retain(|(t, _, _)| !gone(t));
        for (file, list) in [
            ("particles.pvd", &self.particles_pvd),
            ("bonds.pvd", &self.bonds_pvd),
            ("mesh.pvd", &self.mesh_pvd),
            ("tools.pvd", &self.tools_pvd),
        ] {
            if !list.is_empty() {
                write_pvd(&self.dir.join(file), list)?;
            }
        }
        write_pvd_parts(&self.dir.join("simulation.pvd"), &self.all_pvd)
    }

    pub fn snapshot<D: Dim>(&mut self, w: &World<D>) -> io::Result<()> {
        if !self.vtu {
            return Ok(());
        }
        if let Some(fe) = &w.fem {
            self.mesh_snapshot(fe, w.time)?;
        }
        if !w.particles.is_empty() {
            self.particle_snapshot(w)?;
        }
        if !w.tools.is_empty() {
            self.tool_snapshot(w)?;
        }
        self.snapshot += 1;
        write_pvd_parts(&self.dir.join("simulation.pvd"), &self.all_pvd)
    }

    /// The tools' surfaces where they are now (2D: the outline as a polygon in z = 0; 3D:
    /// triangles), with the tool's index and the force on it per cell.
    fn tool_snapshot<D: Dim>(&mut self, w: &World<D>) -> io::Result<()> {
        let (mut points, mut conn, mut offs, mut types) = (vec![], vec![], vec![], vec![]);
        let (mut id, mut force) = (vec![], vec![]);
        for (k, t) in w.tools.iter().enumerate() {
            let base = (points.len() / 3) as i64;
            for v in t.world_vertices() {
                points.extend_from_slice(&v.to3());
            }
            let f = (-t.state.force_on_particles).to3();
            if D::D == 2 {
                // the outline's edges in order: one polygon
                for fc in &t.shape.facets {
                    conn.push(base + fc[0] as i64);
                }
                offs.push(conn.len() as i64);
                types.push(VTK_POLYGON);
                id.push(k as i64);
                force.extend_from_slice(&f);
            } else {
                for fc in &t.shape.facets {
                    conn.extend(fc.iter().map(|&a| base + a as i64));
                    offs.push(conn.len() as i64);
                    types.push(VTK_TRIANGLE);
                    id.push(k as i64);
                    force.extend_from_slice(&f);
                }
            }
        }
        let name = format!("vtk/tools_{:06}.vtu", self.snapshot);
        let grid = Grid {
            points: &points,
            connectivity: &conn,
            offsets: &offs,
            types: &types,
            point_data: vec![],
            cell_data: vec![
                arr("tool", 1, ArrayValues::I64(&id)),
                arr("force", 3, ArrayValues::F64(&force)),
            ],
        };
        write_vtu(&self.dir.join(&name), &grid)?;
        self.all_pvd.push((w.time, 4, name.clone()));
        self.tools_pvd.push((w.time, name));
        write_pvd(&self.dir.join("tools.pvd"), &self.tools_pvd)
    }

    fn particle_snapshot<D: Dim>(&mut self, w: &World<D>) -> io::Result<()> {
        let p = &w.particles;
        let n = p.len();
        let mut points = Vec::with_capacity(3 * n);
        let (mut vel, mut om, mut force, mut disp, mut rot) =
            (Vec::with_capacity(3 * n), vec![], vec![], vec![], vec![]);
        for k in 0..n {
            points.extend_from_slice(&p.x[k].to3());
            vel.extend_from_slice(&p.v[k].to3());
            om.extend_from_slice(&p.w[k].to3());
            force.extend_from_slice(&p.f[k].to3());
            disp.extend_from_slice(&(p.x[k] - p.x_ref[k]).to3());
            rot.extend_from_slice(&D::rot_to3(p.rot[k]));
        }
        let gid: Vec<i64> = p.gid.iter().map(|g| *g as i64).collect();
        let motion: Vec<i64> = p
            .motion
            .iter()
            .map(|m| match m {
                Motion::Free => 0,
                Motion::Fixed => 1,
                Motion::Prescribed => 2,
                Motion::Constrained => 3,
                Motion::ConstrainedAll => 4,
            })
            .collect();
        let conn: Vec<i64> = (0..n as i64).collect();
        let offs: Vec<i64> = (1..=n as i64).collect();
        let types = vec![VTK_VERTEX; n];
        let name = format!("vtk/particles_{:06}.vtu", self.snapshot);
        let mut grid = Grid {
            points: &points,
            connectivity: &conn,
            offsets: &offs,
            types: &types,
            point_data: vec![
                arr("radius", 1, ArrayValues::F64(&p.radius)),
                arr("mass", 1, ArrayValues::F64(&p.mass)),
                arr("velocity", 3, ArrayValues::F64(&vel)),
                arr("angular_velocity", 3, ArrayValues::F64(&om)),
                arr("contact_force", 3, ArrayValues::F64(&force)),
                arr("displacement", 3, ArrayValues::F64(&disp)),
                arr("id", 1, ArrayValues::I64(&gid)),
                arr("motion", 1, ArrayValues::I64(&motion)),
            ],
            cell_data: vec![],
        };
        if w.model.track_orientation {
            grid.point_data
                .push(arr("rotation", 3, ArrayValues::F64(&rot)));
        }
        // the species' index (`[contact] name` 0, then `[[contact.species]]`), where several
        let species: Vec<i64> = if w.model.contacts.len() > 1 {
            p.species.iter().map(|&s| s as i64).collect()
        } else {
            vec![]
        };
        if !species.is_empty() {
            grid.point_data
                .push(arr("species", 1, ArrayValues::I64(&species)));
        }
        // coupling: blending factor and coupling force (multiplier or spring) per particle
        let (mut alpha, mut lambda) = (vec![], vec![]);
        if let Some(c) = &w.coupling {
            alpha = vec![0.0; n];
            lambda = vec![0.0; 3 * n];
            for (q, &k) in c.particle.iter().enumerate() {
                let k = k as usize;
                alpha[k] = c.alpha[q];
                lambda[3 * k..3 * k + 3].copy_from_slice(&c.lambda[q].to3());
            }
        }
        if w.coupling.is_some() {
            grid.point_data
                .push(arr("blend_alpha", 1, ArrayValues::F64(&alpha)));
            grid.point_data
                .push(arr("coupling_force", 3, ArrayValues::F64(&lambda)));
        }
        write_vtu(&self.dir.join(&name), &grid)?;
        let t = w.time;
        self.all_pvd.push((t, 0, name.clone()));
        self.particles_pvd.push((t, name));
        write_pvd(&self.dir.join("particles.pvd"), &self.particles_pvd)?;
        if self.write_bonds {
            let nb = w.bonds.len();
            let (mut c2, mut o2, mut state) = (Vec::with_capacity(2 * nb), vec![], vec![]);
            for (k, b) in w.bonds.iter().enumerate() {
                c2.push(b.i as i64);
                c2.push(b.j as i64);
                o2.push(2 * (k as i64 + 1));
                state.push(b.intact as i64);
            }
            let (fnv, ftv) = bond_forces(w);
            let t2 = vec![VTK_LINE; nb];
            let name = format!("vtk/bonds_{:06}.vtu", self.snapshot);
            let grid = Grid {
                points: &points,
                connectivity: &c2,
                offsets: &o2,
                types: &t2,
                point_data: vec![],
                cell_data: vec![
                    arr("intact", 1, ArrayValues::I64(&state)),
                    arr("normal_force", 1, ArrayValues::F64(&fnv)),
                    arr("tangential_force", 1, ArrayValues::F64(&ftv)),
                ],
            };
            write_vtu(&self.dir.join(&name), &grid)?;
            self.all_pvd.push((t, 1, name.clone()));
            self.bonds_pvd.push((t, name));
            write_pvd(&self.dir.join("bonds.pvd"), &self.bonds_pvd)?;
        }
        Ok(())
    }
}

/// Each bond's normal force (tension positive) and the magnitude of its tangential force, N
/// (2D: per unit thickness), in the bond list's order; zero for a broken bond.
pub fn bond_forces<D: Dim>(w: &World<D>) -> (Vec<f64>, Vec<f64>) {
    let p = &w.particles;
    w.bonds
        .iter()
        .map(|b| {
            let (i, j) = (b.i as usize, b.j as usize);
            if !b.intact {
                return (0.0, 0.0);
            }
            let g = PairGeometry::<D>::new(
                w.model.domain.delta::<D>(p.x[i], p.x[j]),
                p.radius[i],
                p.radius[j],
            );
            let s = w
                .bonds
                .state(b, &g, p.rot[i], p.rot[j], p.radius[i], p.radius[j]);
            (s.fn_tension, s.ft)
        })
        .unzip()
}

/// Where and how the averaged stress is sampled.
pub struct AveragingPlan<D: Dim> {
    pub rve_radius: f64,
    /// The body whose boundary cuts the RVEs (the particles' bounding box at the start).
    pub body: Option<Region>,
    /// Sampling points: named ones first, then the grid (named "").
    pub points: Vec<(String, D::V)>,
}

impl<D: Dim> AveragingPlan<D> {
    /// Grid over the particles' extent at `spacing`, plus the named points.
    pub fn new(
        w: &World<D>,
        rve_radius: f64,
        spacing: f64,
        named: Vec<(String, D::V)>,
        cut: bool,
    ) -> Self {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let (mut body_lo, mut body_hi) = (vec![f64::INFINITY; D::D], vec![f64::NEG_INFINITY; D::D]);
        for (x, r) in w.particles.x.iter().zip(&w.particles.radius) {
            let c = x.to3();
            for k in 0..D::D {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
                body_lo[k] = body_lo[k].min(c[k] - r);
                body_hi[k] = body_hi[k].max(c[k] + r);
            }
        }
        let body = cut.then_some(Region::Box {
            lo: body_lo,
            hi: body_hi,
        });
        let mut points = named;
        let n: Vec<usize> = (0..3)
            .map(|k| {
                if k < D::D {
                    ((hi[k] - lo[k]) / spacing).floor() as usize + 1
                } else {
                    1
                }
            })
            .collect();
        for c in 0..n[2] {
            for b in 0..n[1] {
                for a in 0..n[0] {
                    let q = [
                        lo[0] + a as f64 * spacing,
                        lo[1] + b as f64 * spacing,
                        lo[2] + c as f64 * spacing,
                    ];
                    points.push((String::new(), D::v_from(&q[..D::D])));
                }
            }
        }
        Self {
            rve_radius,
            body,
            points,
        }
    }
}

impl Output {
    /// Averaged stress (eq. 51) at the plan's points: `averaged_stress.csv` (rewritten at
    /// every snapshot, last state) and `vtk/averaged_stress_*.vtu` (points with the stress
    /// tensor), listed as part 3 of `simulation.pvd`.
    pub fn averaged_stress<D: Dim>(
        &mut self,
        w: &World<D>,
        plan: &AveragingPlan<D>,
    ) -> io::Result<()> {
        let m = crate::averaging::particle_moments(w);
        let comps: &[(usize, usize, &str)] = if D::D == 2 {
            &[(0, 0, "sxx"), (1, 1, "syy"), (0, 1, "sxy")]
        } else {
            &[
                (0, 0, "sxx"),
                (1, 1, "syy"),
                (2, 2, "szz"),
                (0, 1, "sxy"),
                (0, 2, "sxz"),
                (1, 2, "syz"),
            ]
        };
        let mut csv = String::from("name");
        for c in ["x", "y", "z"].iter().take(D::D) {
            csv.push_str(&format!(",{c}"));
        }
        for (_, _, n) in comps {
            csv.push_str(&format!(",{n}"));
        }
        // with finite elements, their stress averaged over the same ball (the comparison of
        // the paper's Fig. 24 in an overlap zone), empty where the ball holds no element point
        let fe = w.fem.as_ref().map(|fe| &fe.solid);
        if fe.is_some() {
            for (_, _, n) in comps {
                csv.push_str(&format!(",fe_{n}"));
            }
        }
        csv.push('\n');
        // (Voigt order xx, yy, zz, yz, xz, xy of a tensor component)
        let voigt = |i: usize, j: usize| if i == j { i } else { 6 - i - j };
        let fe_means = fe.map(|solid| {
            let centres: Vec<[f64; 3]> = plan.points.iter().map(|(_, x)| x.to3()).collect();
            solid.ball_mean_stresses(&centres, plan.rve_radius)
        });
        let (mut pts, mut tens, mut fe_tens) = (vec![], vec![], vec![]);
        let cells = crate::averaging::RveCells::of(w);
        for (k, (name, x)) in plan.points.iter().enumerate() {
            let (r, body) = (plan.rve_radius, plan.body.as_ref());
            let s = crate::averaging::rve_stress_near(w, &m, cells.as_ref(), *x, r, body);
            csv.push_str(if name.is_empty() { "grid" } else { name });
            for c in &x.to3()[..D::D] {
                csv.push_str(&format!(",{c:.10e}"));
            }
            for (i, j, _) in comps {
                csv.push_str(&format!(",{:.10e}", s[*i][*j]));
            }
            if let Some(means) = &fe_means {
                let f = means[k];
                for (i, j, _) in comps {
                    match f {
                        Some(f) => csv.push_str(&format!(",{:.10e}", f[voigt(*i, *j)])),
                        None => csv.push(','),
                    }
                }
                // ParaView's order xx, yy, zz, xy, yz, xz; NaN where no element point is near
                let f = f.unwrap_or([f64::NAN; 6]);
                fe_tens.extend([f[0], f[1], f[2], f[5], f[3], f[4]]);
            }
            csv.push('\n');
            pts.extend_from_slice(&x.to3());
            // ParaView's symmetric order xx, yy, zz, xy, yz, xz (symmetrised)
            let sym = |i: usize, j: usize| 0.5 * (s[i][j] + s[j][i]);
            tens.extend([
                sym(0, 0),
                sym(1, 1),
                sym(2, 2),
                sym(0, 1),
                sym(1, 2),
                sym(0, 2),
            ]);
        }
        atomic_write(&self.dir.join("averaged_stress.csv"), csv.as_bytes())?;
        // (`[output] vtu = false`: the table only, as for the snapshots)
        if !self.vtu {
            return Ok(());
        }
        let n = plan.points.len();
        let conn: Vec<i64> = (0..n as i64).collect();
        let offs: Vec<i64> = (1..=n as i64).collect();
        let types = vec![VTK_VERTEX; n];
        let name = format!(
            "vtk/averaged_stress_{:06}.vtu",
            self.snapshot.saturating_sub(1)
        );
        let grid = Grid {
            points: &pts,
            connectivity: &conn,
            offsets: &offs,
            types: &types,
            point_data: if fe.is_some() {
                vec![
                    arr("averaged_stress", 6, ArrayValues::F64(&tens)),
                    arr("fe_stress", 6, ArrayValues::F64(&fe_tens)),
                ]
            } else {
                vec![arr("averaged_stress", 6, ArrayValues::F64(&tens))]
            },
            cell_data: vec![],
        };
        write_vtu(&self.dir.join(&name), &grid)?;
        self.all_pvd.push((w.time, 3, name));
        write_pvd_parts(&self.dir.join("simulation.pvd"), &self.all_pvd)
    }

    /// The mesh in its reference configuration with nodal displacement and velocity and, per
    /// element, the mean strain and stress of its integration points (6 components in
    /// ParaView's order xx, yy, zz, xy, yz, xz) and von Mises. Apply *Warp By Vector* with
    /// `displacement` to see the deformed shape.
    fn mesh_snapshot<D: Dim>(&mut self, fe: &crate::fem::FeBody<D>, t: f64) -> io::Result<()> {
        let s = &fe.solid;
        let m = &s.mesh;
        let points: Vec<f64> = m.nodes.iter().flat_map(|p| *p).collect();
        let conn: Vec<i64> = m.connectivity.iter().map(|&a| a as i64).collect();
        let npe = m.kind.nodes();
        let ne = m.elements();
        let offs: Vec<i64> = (1..=ne).map(|e| (e * npe) as i64).collect();
        let types = vec![m.kind.vtk_type(); ne];
        let disp: Vec<f64> = s.u.iter().flat_map(|u| u.to3()).collect();
        let vel: Vec<f64> = s.v.iter().flat_map(|v| v.to3()).collect();
        let (mut strain, mut stress, mut vm) = (vec![], vec![], vec![]);
        for e in 0..ne {
            let (se, ee) = (s.element_mean(&s.stress, e), s.element_mean(&s.strain, e));
            // Voigt [xx, yy, zz, yz, xz, xy] to ParaView [xx, yy, zz, xy, yz, xz];
            // tensor strains (half the engineering shears)
            stress.extend([se[0], se[1], se[2], se[5], se[3], se[4]]);
            strain.extend([ee[0], ee[1], ee[2], 0.5 * ee[5], 0.5 * ee[3], 0.5 * ee[4]]);
            vm.push(crate::fem::material::von_mises(&se));
        }
        let name = format!("vtk/mesh_{:06}.vtu", self.snapshot);
        let grid = Grid {
            points: &points,
            connectivity: &conn,
            offsets: &offs,
            types: &types,
            point_data: vec![
                arr("displacement", 3, ArrayValues::F64(&disp)),
                arr("velocity", 3, ArrayValues::F64(&vel)),
            ],
            cell_data: vec![
                arr("strain", 6, ArrayValues::F64(&strain)),
                arr("stress", 6, ArrayValues::F64(&stress)),
                arr("von_mises", 1, ArrayValues::F64(&vm)),
            ],
        };
        write_vtu(&self.dir.join(&name), &grid)?;
        self.all_pvd.push((t, 2, name.clone()));
        self.mesh_pvd.push((t, name));
        write_pvd(&self.dir.join("mesh.pvd"), &self.mesh_pvd)
    }
}

fn arr<'a>(name: &'a str, components: usize, values: ArrayValues<'a>) -> DataArray<'a> {
    DataArray {
        name,
        components,
        values,
    }
}
