//! `status.csv`, `probes.csv` and `removed.csv` (DESIGN.md §4). Each row is flushed as it is
//! written, so a killed run keeps every finished row.

use crate::error::{Error, Result};
use crate::sim::Simulation;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Units of the status quantities, for headers and HDF5 attributes.
pub fn unit_of(q: &str) -> &'static str {
    match q {
        "time" => "s",
        "step" | "particles" | "removed" | "contacts" | "wall_contacts" => "1",
        "mean_temperature" | "max_temperature" => "K",
        "removed_mass" => "kg",
        "mass_flow_rate" => "kg/s",
        _ => "J",
    }
}

pub struct CsvOut {
    path: PathBuf,
    w: BufWriter<File>,
}

impl CsvOut {
    pub fn create(path: &Path, header: &str) -> Result<Self> {
        let f = File::create(path).map_err(|e| Error::io(path, e))?;
        let mut out = CsvOut {
            path: path.to_path_buf(),
            w: BufWriter::new(f),
        };
        out.line(header)?;
        Ok(out)
    }
    /// Continue a file written by an earlier run, cutting it back to `len` bytes (its length
    /// at the checkpoint the run continues from).
    pub fn append(path: &Path, len: u64) -> Result<Self> {
        let f = std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .map_err(|e| Error::io(path, e))?;
        let have = f.metadata().map_err(|e| Error::io(path, e))?.len();
        if have < len {
            return Err(Error::io(
                path,
                format!("is {have} bytes long, but the checkpoint expects at least {len}: it was changed after the checkpoint"),
            ));
        }
        f.set_len(len).map_err(|e| Error::io(path, e))?;
        let mut f = f;
        std::io::Seek::seek(&mut f, std::io::SeekFrom::End(0)).map_err(|e| Error::io(path, e))?;
        Ok(CsvOut {
            path: path.to_path_buf(),
            w: BufWriter::new(f),
        })
    }
    /// Bytes written so far (every line is flushed).
    pub fn len(&self) -> Result<u64> {
        self.w
            .get_ref()
            .metadata()
            .map(|m| m.len())
            .map_err(|e| Error::io(&self.path, e))
    }
    pub fn is_empty(&self) -> Result<bool> {
        self.len().map(|l| l == 0)
    }
    /// Force the rows to stable storage (at checkpoints).
    pub fn sync(&mut self) -> Result<()> {
        self.w
            .flush()
            .and_then(|_| self.w.get_ref().sync_data())
            .map_err(|e| Error::io(&self.path, e))
    }
    pub fn line(&mut self, s: &str) -> Result<()> {
        writeln!(self.w, "{s}")
            .and_then(|_| self.w.flush())
            .map_err(|e| Error::io(&self.path, e))
    }
}

/// One `status.csv` row (values of `names`).
pub fn status_row(sim: &Simulation, names: &[String]) -> Vec<f64> {
    names
        .iter()
        .map(|n| sim.quantity(n).unwrap_or(f64::NAN))
        .collect()
}

pub fn fmt_row(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.10e}"))
        .collect::<Vec<_>>()
        .join(",")
}

/// Header of `probes.csv` for a run with or without temperatures and tracked energies.
pub fn probes_header(thermal: bool, tracked: bool) -> String {
    let mut h = String::from("time,id,x,y,z,vx,vy,vz,wx,wy,wz,radius");
    if thermal {
        h.push_str(",temperature");
    }
    if tracked {
        for c in 1..=6 {
            h.push_str(&format!(",surfaceHeating_{c}"));
        }
    }
    h
}

/// Rows of `probes.csv` for the probed ids still in the domain.
pub fn probe_rows(sim: &Simulation, ids: &[u64]) -> Vec<String> {
    let p = &sim.particles;
    let mut rows = Vec::new();
    for &id in ids {
        let Some(k) = sim.index_of(id) else { continue };
        let mut v = vec![
            sim.time,
            id as f64,
            p.x[k].x,
            p.x[k].y,
            p.x[k].z,
            p.v[k].x,
            p.v[k].y,
            p.v[k].z,
            p.omega[k].x,
            p.omega[k].y,
            p.omega[k].z,
            p.radius[k],
        ];
        if let Some(th) = &p.thermal {
            v.push(th.temperature[k]);
        }
        if let Some(h) = &p.heating {
            v.extend_from_slice(&h[k]);
        }
        let mut s = format!("{:.10e},{}", v[0], id);
        for x in &v[2..] {
            s.push_str(&format!(",{x:.10e}"));
        }
        rows.push(s);
    }
    rows
}
