//! `status.csv`, `probes.csv` and `removed.csv` (docs/output.md#csv-files-and-their-units). Each row is flushed as it is
//! written, so a killed run keeps every finished row.

use crate::error::{Error, Result};
use crate::particles::Particles;
use crate::sim::Simulation;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The status quantities that count things (written as integers).
pub const COUNTS: &[&str] = &[
    "step",
    "particles",
    "removed",
    "contacts",
    "wall_contacts",
    "ghosts",
];

/// Units of the status quantities, for headers and HDF5 attributes.
pub fn unit_of(q: &str) -> &'static str {
    match q {
        "time" => "s",
        q if COUNTS.contains(&q) => "1",
        "mean_temperature" | "max_temperature" => "K",
        "removed_mass" | "removed_mass_attrition" => "kg",
        "mass_flow_rate" => "kg/s",
        q if q.starts_with("mesh:") => match q.rsplit_once(':').map_or("", |(_, w)| w) {
            "force_x" | "force_y" | "force_z" => "N",
            "torque" => "N m",
            "power" => "W",
            _ => "J",
        },
        _ => "J",
    }
}

/// A number for a CSV file, with all its digits: the shortest text that reads back as the
/// same f64 (Rust's `{}` and `{:e}` formatting are both shortest round-trip); positional
/// between 1e-5 and 1e16, with an exponent outside (so that 1e-30 or 1e300 stay short).
pub fn fmt_number(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 || !a.is_finite() || (1e-5..1e16).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// A status value for a CSV file: a count as an integer, anything else by [`fmt_number`].
pub fn fmt_value(name: &str, x: f64) -> String {
    if COUNTS.contains(&name) && x.is_finite() && x.fract() == 0.0 {
        format!("{}", x as i64)
    } else {
        fmt_number(x)
    }
}

/// A status value for a terminal line: a count as an integer, anything else with seven
/// significant digits.
pub fn fmt_terminal(name: &str, x: f64) -> String {
    if COUNTS.contains(&name) && x.is_finite() && x.fract() == 0.0 {
        format!("{}", x as i64)
    } else {
        format!("{x:.6e}")
    }
}

/// A CSV output file written row by row, each row flushed as it is written.
pub struct CsvOut {
    path: PathBuf,
    w: BufWriter<File>,
}

impl CsvOut {
    /// Create (or truncate) the file and write its header line.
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
            return Err(Error::OutputShortened {
                file: path.to_path_buf(),
                have,
                expected: len,
            });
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
    /// Whether nothing has been written yet (the file is 0 bytes long).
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
    /// Write one line (a newline is added) and flush it.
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

/// One `status.csv` row of the values `v` of the quantities `names`.
pub fn fmt_row(names: &[String], v: &[f64]) -> String {
    names
        .iter()
        .zip(v)
        .map(|(n, x)| fmt_value(n, *x))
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

/// Rows of `probes.csv` at time `time` (s) for the probed ids among the particles `p`
/// (those still in the domain).
pub fn probe_rows(p: &Particles, time: f64, ids: &[u64]) -> Vec<String> {
    let mut rows = Vec::new();
    for &id in ids {
        let Some(k) = p.id.iter().position(|&i| i == id) else {
            continue;
        };
        let mut v = vec![
            time,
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
        let mut s = format!("{},{id}", fmt_number(v[0]));
        for x in &v[2..] {
            s.push(',');
            s.push_str(&fmt_number(*x));
        }
        rows.push(s);
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_back_exactly_and_counts_are_integers() {
        // a rise of 1e-5 K on 300 K keeps every digit
        for x in [
            300.00001_f64,
            300.0 + 1e-13,
            1.0 / 3.0,
            -2.5e-7,
            6.02214076e23,
            1e-300,
            f64::MAX,
            0.0,
        ] {
            let s = fmt_number(x);
            assert_eq!(s.parse::<f64>().unwrap(), x, "{s}");
            assert!(s.len() <= 24, "{s}");
        }
        assert_eq!(fmt_number(1e-30), "1e-30");
        assert_eq!(fmt_number(0.25), "0.25");
        assert_eq!(fmt_value("particles", 598.0), "598");
        assert_eq!(fmt_value("step", 1e10), "10000000000");
        assert_eq!(fmt_value("time", 598.0), "598");
        assert_eq!(fmt_value("kinetic_energy", 0.5), "0.5");
        assert_eq!(fmt_terminal("removed", 3.0), "3");
        assert_eq!(fmt_terminal("time", 0.5), "5.000000e-1");
        let names = vec!["time".to_string(), "particles".to_string()];
        assert_eq!(fmt_row(&names, &[1e-3, 12.0]), "0.001,12");
    }
}
