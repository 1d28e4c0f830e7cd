//! Running a case end to end: the step loop, status lines (progress bar with ETA on a
//! terminal, plain lines otherwise), `status.csv`, `probes.csv`, `removed.csv`, and a clean
//! stop on Ctrl-C after the current step.

use crate::error::{Error, Result};
use crate::output::csv::{fmt_row, probe_rows, probes_header, status_row, CsvOut};
use crate::setup::Scene;
use crate::sim::Simulation;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Output directory (overrides the case's).
    pub output: Option<PathBuf>,
    pub overwrite: bool,
    /// Print status lines (default true in the CLI).
    pub quiet: bool,
}

#[derive(Debug, Clone)]
pub struct RunSummary {
    pub steps: u64,
    pub time: f64,
    pub wall_seconds: f64,
    pub particles: usize,
    pub removed: usize,
    pub interrupted: bool,
    pub directory: PathBuf,
}

impl RunSummary {
    pub fn particle_steps_per_second(&self, mean_particles: f64) -> f64 {
        mean_particles * self.steps as f64 / self.wall_seconds
    }
}

/// Run a scene to its end time, writing the outputs into the output directory.
pub fn run(scene: &Scene, opts: &RunOptions, stop: Arc<AtomicBool>) -> Result<RunSummary> {
    let dir = opts
        .output
        .clone()
        .unwrap_or_else(|| scene.output.directory.clone());
    let status_path = dir.join("status.csv");
    if status_path.exists() && !opts.overwrite {
        return Err(Error::io(&dir, "holds the output of an earlier run; choose another --output directory or pass --overwrite"));
    }
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let mut sim = Simulation::new(scene);
    let mut frames = Frames::create(&dir, &scene.case.text, &sim, opts.overwrite)?;
    let frame_every = ((scene.output.every / sim.dt()).round() as u64).max(1);
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let names = scene.output.status.clone();
    let mut status = CsvOut::create(&status_path, &names.join(","))?;
    let mut probes = if scene.output.probes.is_empty() {
        None
    } else {
        Some(CsvOut::create(
            &dir.join("probes.csv"),
            &probes_header(
                sim.particles.thermal.is_some(),
                sim.particles.heating.is_some(),
            ),
        )?)
    };
    let mut removed = CsvOut::create(&dir.join("removed.csv"), "time,step,id,x,y,z,vx,vy,vz")?;
    let dt = sim.dt();
    let total_steps = (scene.end_time / dt).round() as u64;
    let status_every = ((scene.output.status_every / dt).round() as u64).max(1);
    let terminal = std::io::stderr().is_terminal() && !opts.quiet;
    let bar = if terminal {
        let b = ProgressBar::with_draw_target(Some(total_steps), ProgressDrawTarget::stderr());
        b.set_style(
            ProgressStyle::with_template(
                "{bar:40} {pos}/{len} steps  {elapsed_precise} ETA {eta_precise}  {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b
    } else {
        ProgressBar::hidden()
    };
    let start = Instant::now();
    let mut written_removed = 0;
    let write_status = |sim: &Simulation,
                        status: &mut CsvOut,
                        probes: &mut Option<CsvOut>,
                        removed: &mut CsvOut,
                        written: &mut usize,
                        rows: &mut Vec<Vec<f64>>|
     -> Result<()> {
        let row = status_row(sim, &names);
        status.line(&fmt_row(&row))?;
        rows.push(row.clone());
        if let Some(pr) = probes.as_mut() {
            for r in probe_rows(sim, &scene.output.probes) {
                pr.line(&r)?;
            }
        }
        for r in &sim.removed[*written..] {
            removed.line(&format!(
                "{:.10e},{},{},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e}",
                r.time, r.step, r.id, r.x.x, r.x.y, r.x.z, r.v.x, r.v.y, r.v.z
            ))?;
        }
        *written = sim.removed.len();
        let line = names
            .iter()
            .zip(&row)
            .map(|(n, v)| format!("{n}={v:.6e}"))
            .collect::<Vec<_>>()
            .join(" ");
        if terminal {
            bar.set_position(sim.step);
            bar.set_message(format!("{} particles", sim.particles.len()));
        } else if !opts.quiet {
            eprintln!("{line}");
        }
        Ok(())
    };
    write_status(
        &sim,
        &mut status,
        &mut probes,
        &mut removed,
        &mut written_removed,
        &mut rows,
    )?;
    frames.write(&mut sim)?;
    let mut interrupted = false;
    let mut failure = None;
    while sim.step < total_steps {
        if let Err(e) = sim.step() {
            failure = Some(e);
            break;
        }
        if sim.step % frame_every == 0 {
            frames.write(&mut sim)?;
        }
        if sim.step % status_every == 0 || sim.step == total_steps {
            write_status(
                &sim,
                &mut status,
                &mut probes,
                &mut removed,
                &mut written_removed,
                &mut rows,
            )?;
        }
        if stop.load(Ordering::Relaxed) {
            interrupted = true;
            write_status(
                &sim,
                &mut status,
                &mut probes,
                &mut removed,
                &mut written_removed,
                &mut rows,
            )?;
            break;
        }
    }
    bar.finish_and_clear();
    // whatever happened, close the files so every finished frame and row stays readable
    frames.finish(&names, &rows)?;
    if let Some(e) = failure {
        return Err(e);
    }
    Ok(RunSummary {
        steps: sim.step,
        time: sim.time,
        wall_seconds: start.elapsed().as_secs_f64(),
        particles: sim.particles.len(),
        removed: sim.removed.len(),
        interrupted,
        directory: dir,
    })
}

/// HDF5 frames of a running simulation.
pub struct Frames {
    writer: crate::output::ResultWriter,
    last_time: f64,
}

fn out_err(e: crate::output::OutputError) -> Error {
    Error::Output(e.to_string())
}

impl Frames {
    pub fn create(
        dir: &std::path::Path,
        case_text: &str,
        sim: &Simulation,
        overwrite: bool,
    ) -> Result<Self> {
        let verts: Vec<Vec<[f64; 3]>> = sim
            .meshes
            .iter()
            .map(|m| m.ref_vertices.iter().map(|v| [v.x, v.y, v.z]).collect())
            .collect();
        let geoms: Vec<crate::output::WallGeometry> = sim
            .meshes
            .iter()
            .zip(&verts)
            .map(|(m, v)| crate::output::WallGeometry {
                id: &m.id,
                vertices: v,
                triangles: &m.triangles,
            })
            .collect();
        let writer = crate::output::ResultWriter::create(dir, case_text, &geoms, overwrite)
            .map_err(out_err)?;
        Ok(Frames {
            writer,
            last_time: 0.0,
        })
    }

    /// Write the current state as a frame; the heat flux is the energy received since the
    /// previous frame over the triangle area and the elapsed time.
    pub fn write(&mut self, sim: &mut Simulation) -> Result<()> {
        let p = &sim.particles;
        let arr = |v: &[crate::laws::V3]| -> Vec<[f64; 3]> {
            v.iter().map(|x| [x.x, x.y, x.z]).collect()
        };
        let (x, v, w) = (arr(&p.x), arr(&p.v), arr(&p.omega));
        let frame = crate::output::ParticleFrame {
            ids: &p.id,
            position: &x,
            velocity: &v,
            omega: &w,
            radius: &p.radius,
            temperature: p.thermal.as_ref().map(|t| &t.temperature[..]),
            surface_heating: p.heating.as_deref(),
        };
        let elapsed = sim.time - self.last_time;
        struct WallData {
            vertices: Vec<[f64; 3]>,
            temperature: Vec<f64>,
            heat: Vec<[f64; 3]>,
            conduction: Vec<f64>,
            flux: Vec<f64>,
        }
        let data: Vec<WallData> = sim
            .meshes
            .iter_mut()
            .filter(|m| !m.removed)
            .map(|m| {
                let nt = m.triangle_count();
                let vertices = m.current_vertices();
                match m.thermal.as_mut() {
                    Some(th) => {
                        let flux = th
                            .since_frame
                            .iter()
                            .zip(&m.topo.area)
                            .map(|(e, a)| {
                                if elapsed > 0.0 && *a > 0.0 {
                                    e / (a * elapsed)
                                } else {
                                    0.0
                                }
                            })
                            .collect();
                        th.since_frame.iter_mut().for_each(|e| *e = 0.0);
                        WallData {
                            vertices,
                            temperature: th.temperature.clone(),
                            heat: th.heat_received.clone(),
                            conduction: th.conduction.clone(),
                            flux,
                        }
                    }
                    None => WallData {
                        vertices,
                        temperature: vec![f64::NAN; nt],
                        heat: vec![[0.0; 3]; nt],
                        conduction: vec![0.0; nt],
                        flux: vec![0.0; nt],
                    },
                }
            })
            .collect();
        let walls: Vec<crate::output::WallFrame> = sim
            .meshes
            .iter()
            .filter(|m| !m.removed)
            .zip(&data)
            .map(|(m, d)| crate::output::WallFrame {
                id: &m.id,
                vertices: &d.vertices,
                temperature: &d.temperature,
                heat_received: &d.heat,
                conduction: &d.conduction,
                heat_flux: &d.flux,
            })
            .collect();
        self.writer
            .write_frame(sim.time, sim.step, &frame, &walls)
            .map_err(out_err)?;
        self.last_time = sim.time;
        Ok(())
    }

    pub fn finish(mut self, names: &[String], rows: &[Vec<f64>]) -> Result<()> {
        let units: Vec<&str> = names
            .iter()
            .map(|n| crate::output::csv::unit_of(n))
            .collect();
        self.writer
            .write_status(names, &units, rows)
            .map_err(out_err)?;
        self.writer.finish().map_err(out_err)
    }
}
