//! Output stage: result.h5 + XDMF written by `ResultWriter`, read back by the crate's
//! readers, by hdf5-pure directly, by `tests/check_h5.py` (when h5py is available),
//! and after a SIGKILL.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use hdf5_pure::{AttrValue, File};
use thermogran::output::{
    list_meshes, read_wall_frame, read_wall_info, OutputError, ParticleFrame, ResultWriter,
    WallFrame, WallGeometry, PARTICLES_XDMF, RESULT_FILE, WALLS_XDMF,
};

fn out_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("target")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Deterministic synthetic particle state, so a reader can check values by id.
struct Particles {
    ids: Vec<u64>,
    pos: Vec<[f64; 3]>,
    vel: Vec<[f64; 3]>,
    omega: Vec<[f64; 3]>,
    radius: Vec<f64>,
    temp: Vec<f64>,
    heat: Vec<[f64; 6]>,
}

fn pos_of(id: u64, frame: usize) -> [f64; 3] {
    [
        id as f64 * 0.01,
        frame as f64 * 0.001,
        -(id as f64) * frame as f64 * 1e-4,
    ]
}

fn particles(ids: Vec<u64>, frame: usize) -> Particles {
    let f = frame as f64;
    Particles {
        pos: ids.iter().map(|&i| pos_of(i, frame)).collect(),
        vel: ids.iter().map(|&i| [0.0, 0.0, -(i as f64) - f]).collect(),
        omega: ids.iter().map(|&i| [i as f64, f, 0.5]).collect(),
        radius: ids.iter().map(|&i| 0.001 + i as f64 * 1e-6).collect(),
        temp: ids.iter().map(|&i| 293.15 + i as f64 + f).collect(),
        heat: ids
            .iter()
            .map(|&i| [i as f64, f, 1.0, 2.0, 3.0, 4.0 + f])
            .collect(),
        ids,
    }
}

impl Particles {
    fn frame(&self) -> ParticleFrame<'_> {
        ParticleFrame {
            ids: &self.ids,
            position: &self.pos,
            velocity: &self.vel,
            omega: &self.omega,
            radius: &self.radius,
            temperature: Some(&self.temp),
            surface_heating: Some(&self.heat),
            removed_mass_attrition: None,
            compaction: None,
            breakage: None,
        }
    }
}

struct Mesh {
    id: &'static str,
    vertices: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
}

fn meshes() -> Vec<Mesh> {
    // A unit square of two triangles and a strip of four.
    let square = Mesh {
        id: "hopper",
        vertices: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
    };
    let strip = Mesh {
        id: "gate",
        vertices: (0..6)
            .map(|i| [i as f64 * 0.1, (i % 2) as f64 * 0.1, 0.2])
            .collect(),
        triangles: vec![[0, 1, 2], [1, 3, 2], [2, 3, 4], [3, 5, 4]],
    };
    vec![square, strip]
}

struct WallData {
    vertices: Vec<[f64; 3]>,
    temp: Vec<f64>,
    heat: Vec<[f64; 3]>,
    cond: Vec<f64>,
    flux: Vec<f64>,
    load: Vec<f64>,
}

fn wall_data(m: &Mesh, frame: usize) -> WallData {
    let f = frame as f64;
    let nt = m.triangles.len();
    WallData {
        vertices: m
            .vertices
            .iter()
            .map(|v| [v[0], v[1], v[2] - f * 0.01])
            .collect(),
        temp: (0..nt).map(|t| 293.15 + t as f64 + f).collect(),
        heat: (0..nt).map(|t| [t as f64, f, 0.25]).collect(),
        cond: (0..nt).map(|t| t as f64 * f).collect(),
        flux: (0..nt).map(|t| 100.0 * t as f64 + f).collect(),
        load: (0..nt).map(|t| 0.5 * t as f64 + 2.0 * f).collect(),
    }
}

fn wall_frame<'a>(id: &'a str, d: &'a WallData) -> WallFrame<'a> {
    WallFrame {
        id,
        vertices: &d.vertices,
        temperature: &d.temp,
        heat_received: &d.heat,
        conduction: &d.cond,
        heat_flux: &d.flux,
        normal_load: &d.load,
    }
}

fn geometry(ms: &[Mesh]) -> Vec<WallGeometry<'_>> {
    ms.iter()
        .map(|m| WallGeometry {
            id: m.id,
            vertices: &m.vertices,
            triangles: &m.triangles,
        })
        .collect()
}

/// Particle ids per frame: outlet removal shrinks the set; frame 3 is empty.
fn ids_of_frame(frame: usize) -> Vec<u64> {
    match frame {
        0 | 1 => (1..=5).collect(),
        2 => vec![1, 2, 4],
        3 => vec![],
        4 => vec![2, 4],
        _ => vec![2, 4, 6, 7],
    }
}

const TIMES: [f64; 6] = [0.0, 0.01, 0.02, 0.03, 0.045, 0.05];
const CASE: &str = "version = 1\n[simulation]\nend_time = 0.05 # \"quoted\" <tag> & more\n";

/// Writes the sample result: 6 frames, the gate mesh removed after frame 2.
fn write_sample(dir: &Path) {
    let ms = meshes();
    let mut w = ResultWriter::create(dir, CASE, &geometry(&ms), true).unwrap();
    let mut probes = String::from("time,id,x,y,z,vx,vy,vz\n");
    for (frame, &t) in TIMES.iter().enumerate() {
        let p = particles(ids_of_frame(frame), frame);
        for (k, &id) in p.ids.iter().enumerate() {
            if id <= 2 {
                let (x, v) = (p.pos[k], p.vel[k]);
                probes.push_str(&format!(
                    "{t:?},{id},{:?},{:?},{:?},{:?},{:?},{:?}\n",
                    x[0], x[1], x[2], v[0], v[1], v[2]
                ));
            }
        }
        let data: Vec<WallData> = ms.iter().map(|m| wall_data(m, frame)).collect();
        let walls: Vec<WallFrame> = ms
            .iter()
            .zip(&data)
            .filter(|(m, _)| m.id != "gate" || frame <= 2)
            .map(|(m, d)| wall_frame(m.id, d))
            .collect();
        w.write_frame(t, frame as u64 * 100, &p.frame(), &walls)
            .unwrap();
    }
    let names: Vec<String> = ["time", "particles", "kinetic_energy"]
        .map(String::from)
        .to_vec();
    let rows: Vec<Vec<f64>> = TIMES
        .iter()
        .enumerate()
        .map(|(f, &t)| vec![t, ids_of_frame(f).len() as f64, 1e-3 * f as f64])
        .collect();
    w.write_status(&names, &["s", "1", "J"], &rows[..3])
        .unwrap();
    w.write_status(&names, &["s", "1", "J"], &rows).unwrap(); // rewriting is fine
    w.finish().unwrap();
    std::fs::write(dir.join("probes.csv"), probes).unwrap();
}

// ---------------------------------------------------------------------------------
// a tiny XML check: balanced tags, and the HDF data items (dimensions, file, path)

struct HdfRef {
    dims: Vec<u64>,
    file: String,
    path: String,
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let start = tag.find(&key)? + key.len();
    let len = tag[start..].find('"')?;
    Some(&tag[start..start + len])
}

/// Checks the tags balance; returns the HDF data items and the number of `<Time` tags.
fn parse_xdmf(xml: &str) -> (Vec<HdfRef>, usize) {
    let mut stack: Vec<String> = Vec::new();
    let mut refs = Vec::new();
    let mut times = 0;
    let mut rest = xml;
    while let Some(open) = rest.find('<') {
        let close = open + rest[open..].find('>').expect("unterminated tag");
        let tag = &rest[open + 1..close];
        let after = &rest[close + 1..];
        if tag.starts_with('?') || tag.starts_with('!') {
        } else if let Some(name) = tag.strip_prefix('/') {
            let top = stack.pop().unwrap_or_else(|| panic!("stray </{name}>"));
            assert_eq!(top, name.trim(), "mismatched closing tag");
        } else {
            let name = tag.split_whitespace().next().unwrap().trim_end_matches('/');
            if name == "Time" {
                times += 1;
            }
            if name == "DataItem" && attr(tag, "Format") == Some("HDF") {
                let text = &after[..after.find('<').unwrap()];
                let text = unescape(text.trim());
                let (file, path) = text.split_once(':').expect("HDF item is FILE:/PATH");
                refs.push(HdfRef {
                    dims: attr(tag, "Dimensions")
                        .unwrap()
                        .split_whitespace()
                        .map(|d| d.parse().unwrap())
                        .collect(),
                    file: file.to_string(),
                    path: path.to_string(),
                });
            }
            if !tag.ends_with('/') {
                stack.push(name.to_string());
            }
        }
        rest = after;
    }
    assert!(stack.is_empty(), "unclosed tags: {stack:?}");
    (refs, times)
}

/// Every `result.h5:/path` an XDMF file names exists with the stated dimensions.
fn check_xdmf(dir: &Path, name: &str) -> usize {
    let xml = std::fs::read_to_string(dir.join(name)).unwrap();
    let (refs, times) = parse_xdmf(&xml);
    let file = File::open(dir.join(RESULT_FILE)).unwrap();
    for r in &refs {
        assert_eq!(r.file, RESULT_FILE, "{name}: HDF path must be relative");
        let shape = file
            .dataset(&r.path)
            .unwrap_or_else(|e| panic!("{name} names {} which is missing: {e}", r.path))
            .shape()
            .unwrap();
        assert_eq!(shape, r.dims, "{name}: {} dimensions", r.path);
    }
    assert!(!refs.is_empty() || times == 0);
    times
}

fn python_with_h5py() -> Option<PathBuf> {
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    [venv, PathBuf::from("python3")].into_iter().find(|py| {
        Command::new(py)
            .args(["-c", "import h5py, numpy"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    })
}

fn run_check_h5(dir: &Path, probes: bool) {
    let Some(py) = python_with_h5py() else {
        // in CI (`.ci/run` sets CI) the independent reader must run: a missing
        // environment is a failure there, not a silent pass
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but no Python with h5py and numpy was found (.venv/bin/python or python3): run .ci/setup_python.sh"
        );
        eprintln!("note: h5py not available (run .ci/setup_python.sh); skipping tests/check_h5.py");
        return;
    };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/check_h5.py");
    let mut cmd = Command::new(py);
    cmd.arg(script).arg(dir);
    if probes {
        cmd.arg("--probes").arg(dir.join("probes.csv"));
    }
    let out = cmd.output().unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{text}");
    assert!(out.status.success(), "check_h5.py failed:\n{text}");
}

// ---------------------------------------------------------------------------------

/// The root attributes: the case text, the format version, the writer's version.
fn check_root_attributes(file: &File) {
    let root = file.root().attrs().unwrap();
    assert_eq!(root["case"], AttrValue::VarLenString(CASE.into()));
    assert_eq!(root["format_version"], AttrValue::I64(3));
    assert!(matches!(&root["thermogran_version"], AttrValue::VarLenString(v) if !v.is_empty()));
}

/// Every particle frame: its time and step, the datasets' shapes and units, the values by id.
fn check_particle_frames(file: &File) {
    for (frame, &t) in TIMES.iter().enumerate() {
        let g = format!("particles/frames/{frame:06}");
        let attrs = file.group(&g).unwrap().attrs().unwrap();
        assert_eq!(attrs["time"], AttrValue::F64(t));
        assert_eq!(attrs["step"], AttrValue::U64(frame as u64 * 100));
        let want = ids_of_frame(frame);
        let n = want.len() as u64;
        let ds = |name: &str| file.dataset(&format!("{g}/{name}")).unwrap();
        assert_eq!(ds("position").shape().unwrap(), vec![n, 3]);
        for c in 1..=6 {
            assert_eq!(ds(&format!("surfaceHeating_{c}")).shape().unwrap(), vec![n]);
        }
        assert_eq!(ds("temperature").shape().unwrap(), vec![n]);
        assert!(
            matches!(&ds("omega").attrs().unwrap()["units"], AttrValue::VarLenString(u) if u == "rad/s")
        );
        if n > 0 {
            assert_eq!(ds("id").read_u64().unwrap(), want);
            assert_eq!(ds("index").read_u64().unwrap(), (0..n).collect::<Vec<_>>());
            let pos = ds("position").read_f64().unwrap();
            for (k, &id) in want.iter().enumerate() {
                assert_eq!(pos[3 * k..3 * k + 3], pos_of(id, frame));
            }
        }
    }
}

/// The status time series: the particle count of each row, with its unit.
fn check_status(file: &File) {
    let st = file.dataset("status/particles").unwrap();
    assert_eq!(st.read_f64().unwrap(), vec![5.0, 5.0, 3.0, 0.0, 2.0, 4.0]);
    assert_eq!(
        st.attrs().unwrap()["units"],
        AttrValue::VarLenString("1".into())
    );
}

/// The crate's wall readers give back the meshes, their frames and fields as written.
fn check_wall_readers(h5: &Path) {
    assert_eq!(list_meshes(h5).unwrap(), vec!["gate", "hopper"]);
    let ms = meshes();
    let hopper = read_wall_info(h5, "hopper").unwrap();
    assert_eq!(hopper.vertices0, ms[0].vertices);
    assert_eq!(hopper.triangles, ms[0].triangles);
    assert_eq!(hopper.times, TIMES.to_vec());
    assert_eq!(hopper.frames, 6);
    let gate = read_wall_info(h5, "gate").unwrap();
    assert_eq!(gate.frames, 3, "the gate was removed after frame 2");
    assert_eq!(gate.frame_numbers, vec![0, 1, 2]);

    let (t, v, temp) = read_wall_frame(h5, "hopper", "temperature", None).unwrap();
    let last = wall_data(&ms[0], 5);
    assert_eq!((t, v, temp), (0.05, last.vertices, last.temp));
    let (t, _, flux) = read_wall_frame(h5, "gate", "heat_flux", Some(1)).unwrap();
    assert_eq!((t, flux), (0.01, wall_data(&ms[1], 1).flux));
    let (_, _, total) = read_wall_frame(h5, "gate", "heat_received_total", None).unwrap();
    let d = wall_data(&ms[1], 2);
    assert_eq!(
        total,
        d.heat
            .iter()
            .map(|h| h[0] + h[1] + h[2])
            .collect::<Vec<_>>()
    );
}

/// A wall reader's errors name the file (and, for an unknown mesh, the meshes there are).
fn check_wall_reader_errors(h5: &Path) {
    let e = read_wall_frame(h5, "chute", "temperature", None).unwrap_err();
    assert!(matches!(e, OutputError::UnknownMesh { .. }));
    assert!(
        e.to_string().contains("result.h5") && e.to_string().contains("hopper"),
        "{e}"
    );
    let e = read_wall_frame(h5, "gate", "temperature", Some(3)).unwrap_err();
    assert!(e.to_string().contains("result.h5"), "{e}");
    assert!(read_wall_frame(h5, "gate", "stress", None).is_err());
}

/// The pressure is the stored normal load over each triangle's area in that frame.
fn check_pressure(h5: &Path) {
    let ms = meshes();
    let (_, v, p) = read_wall_frame(h5, "gate", "pressure", Some(1)).unwrap();
    let d = wall_data(&ms[1], 1);
    for ((t, p), f) in ms[1].triangles.iter().zip(&p).zip(&d.load) {
        let [a, b, c] = t.map(|k| thermogran::laws::V3::from(v[k as usize]));
        let area = 0.5 * (b - a).cross(&(c - a)).norm();
        assert!(
            (p - f / area).abs() <= 1e-12 * (f / area).abs(),
            "{p} vs {f} / {area}"
        );
    }
    assert_eq!(
        read_wall_frame(h5, "gate", "normal_load", Some(1))
            .unwrap()
            .2,
        d.load
    );
}

/// The XDMF files parse and name only datasets that exist, with the stated dimensions;
/// the text of the particles' and the walls' file.
fn check_xdmf_files(dir: &Path) -> (String, String) {
    assert_eq!(check_xdmf(dir, PARTICLES_XDMF), 6);
    assert_eq!(check_xdmf(dir, WALLS_XDMF), 6 + 3);
    let px = std::fs::read_to_string(dir.join(PARTICLES_XDMF)).unwrap();
    assert!(px.contains("TopologyType=\"Polyvertex\" NumberOfElements=\"0\""));
    assert!(!px.contains("result.h5:/particles/frames/000003/"));
    let wx = std::fs::read_to_string(dir.join(WALLS_XDMF)).unwrap();
    assert!(wx.contains("Center=\"Cell\"") && wx.contains("TopologyType=\"Triangle\""));
    (px, wx)
}

#[test]
fn output_h5_sample_round_trip() {
    let dir = out_dir("output_h5_sample");
    write_sample(&dir);
    let h5 = dir.join(RESULT_FILE);
    let file = File::open(&h5).unwrap();
    check_root_attributes(&file);
    check_particle_frames(&file);
    check_status(&file);
    drop(file);
    check_wall_readers(&h5);
    check_wall_reader_errors(&h5);
    check_pressure(&h5);
    let (px, wx) = check_xdmf_files(&dir);
    eprintln!(
        "sample: result.h5 {} bytes, particles.xdmf {} bytes, walls.xdmf {} bytes",
        std::fs::metadata(&h5).unwrap().len(),
        px.len(),
        wx.len()
    );
    run_check_h5(&dir, true);
}

#[test]
fn output_h5_refuses_to_overwrite_without_the_flag() {
    let dir = out_dir("output_h5_overwrite");
    let ms = meshes();
    ResultWriter::create(&dir, CASE, &geometry(&ms), false)
        .unwrap()
        .finish()
        .unwrap();
    let e = ResultWriter::create(&dir, CASE, &geometry(&ms), false).unwrap_err();
    assert!(matches!(e, OutputError::AlreadyExists { .. }), "{e:?}");
    assert!(e.to_string().contains("result.h5"), "{e}");
    let w = ResultWriter::create(&dir, "version = 1\n", &geometry(&ms), true).unwrap();
    w.finish().unwrap();
    let f = File::open(dir.join(RESULT_FILE)).unwrap();
    assert_eq!(
        f.root().attrs().unwrap()["case"],
        AttrValue::VarLenString("version = 1\n".into())
    );
}

#[test]
fn output_h5_rejects_inconsistent_frames() {
    let dir = out_dir("output_h5_invalid");
    let ms = meshes();
    let mut w = ResultWriter::create(&dir, CASE, &geometry(&ms), true).unwrap();
    let mut p = particles(vec![1, 2, 3], 0);
    p.radius.pop();
    let e = w.write_frame(0.0, 0, &p.frame(), &[]).unwrap_err();
    assert!(e.to_string().contains("radius"), "{e}");
    let p = particles(vec![1, 2, 3], 0);
    let d = wall_data(&ms[1], 0);
    let e = w
        .write_frame(0.0, 0, &p.frame(), &[wall_frame("hopper", &d)])
        .unwrap_err();
    assert!(e.to_string().contains("hopper"), "{e}");
    let e = w
        .write_frame(0.0, 0, &p.frame(), &[wall_frame("chute", &d)])
        .unwrap_err();
    assert!(e.to_string().contains("chute"), "{e}");
    // nothing was written by the refused frames
    w.write_frame(0.0, 0, &p.frame(), &[]).unwrap();
    assert_eq!(w.next_frame(), 1);
    w.finish().unwrap();
}

#[test]
fn output_h5_append_after_restart() {
    let dir = out_dir("output_h5_append");
    let ms = meshes();
    let geo = geometry(&ms);
    let mut w = ResultWriter::create(&dir, CASE, &geo, true).unwrap();
    for (frame, &t) in TIMES.iter().enumerate().take(4) {
        let p = particles(ids_of_frame(frame), frame);
        let d = wall_data(&ms[0], frame);
        w.write_frame(t, frame as u64, &p.frame(), &[wall_frame("hopper", &d)])
            .unwrap();
    }
    w.finish().unwrap();
    // restart from a checkpoint taken after frame 1: frames 2 and 3 are written again
    let mut w = ResultWriter::append(&dir, 2).unwrap();
    for (frame, &t) in TIMES.iter().enumerate().skip(2) {
        let p = particles(ids_of_frame(frame), frame);
        let d = wall_data(&ms[0], frame);
        w.write_frame(t, frame as u64, &p.frame(), &[wall_frame("hopper", &d)])
            .unwrap();
    }
    w.finish().unwrap();
    let h5 = dir.join(RESULT_FILE);
    assert_eq!(read_wall_info(&h5, "hopper").unwrap().times, TIMES.to_vec());
    assert_eq!(check_xdmf(&dir, PARTICLES_XDMF), 6);
    assert_eq!(check_xdmf(&dir, WALLS_XDMF), 6);
    // a gap is refused with a message naming the file
    let e = ResultWriter::append(&dir, 9).unwrap_err();
    assert!(
        e.to_string().contains("result.h5") && e.to_string().contains("frame 9"),
        "{e}"
    );
    assert!(ResultWriter::append(&out_dir("output_h5_append_none"), 0).is_err());
}

const WRITER_ENV: &str = "THERMOGRAN_OUTPUT_H5_KILL_DIR";
const KILL_TEST: &str = "output_h5::output_h5_survives_sigkill";

/// The child's body: writes frames until killed (bounded, should the parent vanish).
fn endless_writer(dir: &Path) {
    let ms = meshes();
    let mut w = ResultWriter::create(dir, CASE, &geometry(&ms), true).unwrap();
    let start = Instant::now();
    for frame in 0..20_000usize {
        if start.elapsed() > Duration::from_secs(120) {
            break;
        }
        let n = 2000 - (frame % 7) * 100;
        let p = particles((1..=n as u64).collect(), frame);
        let d = wall_data(&ms[0], frame);
        w.write_frame(
            frame as f64 * 1e-3,
            frame as u64,
            &p.frame(),
            &[wall_frame("hopper", &d)],
        )
        .unwrap();
    }
}

#[test]
fn output_h5_survives_sigkill() {
    if let Ok(dir) = std::env::var(WRITER_ENV) {
        endless_writer(Path::new(&dir));
        return;
    }
    let dir = out_dir("output_h5_sigkill");
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([KILL_TEST, "--exact", "--nocapture", "--test-threads=1"])
        .env(WRITER_ENV, &dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let xdmf = dir.join(PARTICLES_XDMF);
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let frames = std::fs::read_to_string(&xdmf).map_or(0, |x| x.matches("<Time ").count());
        if frames >= 4 {
            break;
        }
        if Instant::now() > deadline || child.try_wait().unwrap().is_some() {
            let _ = child.kill();
            panic!("the writer child wrote {frames} frames before the deadline or exited");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL, mid-way through some frame
    child.wait().unwrap();

    // Every frame the XDMF names is in the file and readable; the file may hold one more.
    let listed = check_xdmf(&dir, PARTICLES_XDMF);
    check_xdmf(&dir, WALLS_XDMF);
    let h5 = dir.join(RESULT_FILE);
    let file = File::open(&h5).unwrap();
    let groups = file.group("particles/frames").unwrap().groups().unwrap();
    assert!(
        groups.len() >= listed && listed >= 4,
        "{} groups, {listed} listed",
        groups.len()
    );
    for frame in 0..groups.len() {
        let g = format!("particles/frames/{frame:06}");
        let ids = file
            .dataset(&format!("{g}/id"))
            .unwrap()
            .read_u64()
            .unwrap();
        let pos = file
            .dataset(&format!("{g}/position"))
            .unwrap()
            .read_f64()
            .unwrap();
        assert_eq!(ids.len(), 2000 - (frame % 7) * 100);
        assert_eq!(pos[pos.len() - 3..], pos_of(ids.len() as u64, frame));
    }
    let info = read_wall_info(&h5, "hopper").unwrap();
    assert_eq!(info.frames, groups.len());
    eprintln!(
        "killed after {listed} listed frames, {} in the file",
        groups.len()
    );
    run_check_h5(&dir, false);
}

/// Scale check, run by hand: `cargo test --test all output_h5_scale -- --ignored --nocapture`.
#[test]
#[ignore]
fn output_h5_scale() {
    let dir = out_dir("output_h5_scale");
    let n = 10_000usize;
    let grid = |k: usize| -> Mesh {
        let side = 32u32; // 32×32 vertices, 2·31² = 1922 triangles
        let vertices = (0..side * side)
            .map(|i| [(i % side) as f64, (i / side) as f64, k as f64])
            .collect();
        let mut triangles = Vec::new();
        for y in 0..side - 1 {
            for x in 0..side - 1 {
                let v = y * side + x;
                triangles.push([v, v + 1, v + side]);
                triangles.push([v + 1, v + side + 1, v + side]);
            }
        }
        Mesh {
            id: ["hopper", "gate"][k],
            vertices,
            triangles,
        }
    };
    let ms = vec![grid(0), grid(1)];
    let mut w = ResultWriter::create(&dir, CASE, &geometry(&ms), true).unwrap();
    let start = Instant::now();
    let frames = 150;
    for frame in 0..frames {
        let p = particles((1..=n as u64).collect(), frame);
        let data: Vec<WallData> = ms.iter().map(|m| wall_data(m, frame)).collect();
        let walls: Vec<WallFrame> = ms
            .iter()
            .zip(&data)
            .map(|(m, d)| wall_frame(m.id, d))
            .collect();
        w.write_frame(frame as f64 * 0.01, frame as u64, &p.frame(), &walls)
            .unwrap();
    }
    let per_frame = start.elapsed() / frames as u32;
    w.finish().unwrap();
    let size = std::fs::metadata(dir.join(RESULT_FILE)).unwrap().len();
    eprintln!(
        "{frames} frames of {n} particles + 2 meshes of 1922 triangles: {per_frame:?} per frame, \
         result.h5 {:.1} MB ({:.0} kB/frame), particles.xdmf {} kB",
        size as f64 / 1e6,
        size as f64 / 1e3 / frames as f64,
        std::fs::metadata(dir.join(PARTICLES_XDMF)).unwrap().len() / 1000
    );
    assert_eq!(check_xdmf(&dir, PARTICLES_XDMF), frames);
}

#[test]
fn output_h5_compressed_frames_read_back() {
    let dir = out_dir("output_h5_compressed");
    let ms = meshes();
    let mut w = ResultWriter::create(&dir, CASE, &geometry(&ms), true).unwrap();
    w.set_compression(Some(4));
    for (frame, n) in [(0usize, 20_000u64), (1, 0), (2, 17)] {
        let p = particles((1..=n).collect(), frame);
        let d = wall_data(&ms[0], frame);
        w.write_frame(
            frame as f64,
            frame as u64,
            &p.frame(),
            &[wall_frame("hopper", &d)],
        )
        .unwrap();
    }
    w.finish().unwrap();
    let file = File::open(dir.join(RESULT_FILE)).unwrap();
    let pos = file.dataset("particles/frames/000000/position").unwrap();
    assert_eq!(pos.chunk_shape().unwrap(), Some(vec![16_384, 3]));
    let data = pos.read_f64().unwrap();
    assert_eq!(data[3 * 19_999..], pos_of(20_000, 0));
    let ids = file
        .dataset("particles/frames/000002/id")
        .unwrap()
        .read_u64()
        .unwrap();
    assert_eq!(ids, (1..=17).collect::<Vec<_>>());
    let size = std::fs::metadata(dir.join(RESULT_FILE)).unwrap().len();
    assert!(size < 20_000 * 160, "compressed size {size}");
    assert_eq!(check_xdmf(&dir, PARTICLES_XDMF), 3);
    run_check_h5(&dir, false);
}

/// Many small frames, run by hand: the cost of a frame must not grow much with their
/// number (each commit rebuilds the `frames` group header, which lists every frame).
#[test]
#[ignore]
fn output_h5_many_frames() {
    let dir = out_dir("output_h5_many_frames");
    let ms = meshes();
    let mut w = ResultWriter::create(&dir, CASE, &geometry(&ms), true).unwrap();
    let frames: usize = std::env::var("THERMOGRAN_FRAMES").map_or(1000, |v| v.parse().unwrap());
    let mut lap = Instant::now();
    for frame in 0..frames {
        let p = particles((1..=10).collect(), frame);
        let d = wall_data(&ms[0], frame);
        w.write_frame(
            frame as f64,
            frame as u64,
            &p.frame(),
            &[wall_frame("hopper", &d)],
        )
        .unwrap();
        if (frame + 1) % 500 == 0 {
            eprintln!(
                "frames {}..{}: {:?} per frame",
                frame - 499,
                frame,
                lap.elapsed() / 500
            );
            lap = Instant::now();
        }
    }
    w.finish().unwrap();
    let size = std::fs::metadata(dir.join(RESULT_FILE)).unwrap().len();
    eprintln!("result.h5 {:.1} MB", size as f64 / 1e6);
    assert_eq!(
        read_wall_info(&dir.join(RESULT_FILE), "hopper")
            .unwrap()
            .frames,
        frames
    );
}
