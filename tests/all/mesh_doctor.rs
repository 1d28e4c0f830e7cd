//! STL import and the mesh doctor (docs/physics.md#stl-import), and the mesh generators:
//! every repair is checked against its documented count, every bad input gives an error
//! (never a panic), generated vertices lie on the analytic surfaces.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use thermogran::mesh::generate::*;
use thermogran::mesh::import::*;

// ------------------------------------------------------------------------------------
// Helpers
// ------------------------------------------------------------------------------------

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A fresh, unique temporary directory for one test.
fn tmp_dir(tag: &str) -> PathBuf {
    let n = COUNTER.fetch_add(1, Ordering::SeqCst);
    let dir = std::env::temp_dir().join(format!(
        "thermogran_mesh_doctor_{}_{}_{}",
        std::process::id(),
        tag,
        n
    ));
    std::fs::create_dir_all(&dir).expect("create temp dir");
    dir
}

fn tmp_file(tag: &str, name: &str) -> PathBuf {
    tmp_dir(tag).join(name)
}

fn load(path: &Path) -> Result<(RawMesh, DoctorReport), MeshError> {
    load_stl(path, &LoadOptions::default())
}

fn error_text(r: Result<(RawMesh, DoctorReport), MeshError>) -> String {
    match r {
        Ok((m, rep)) => panic!(
            "expected an error, got a mesh of {} triangles: {rep}",
            m.triangles.len()
        ),
        Err(e) => {
            assert!(matches!(e, MeshError::Invalid { .. }), "{e:?}");
            e.to_string()
        }
    }
}

/// Triangle soup of an indexed mesh.
fn soup(m: &RawMesh) -> Vec<Triangle> {
    m.triangles
        .iter()
        .map(|t| t.map(|i| m.vertices[i as usize]))
        .collect()
}

/// An (unwelded) mesh from a soup: three fresh vertices per triangle.
fn from_soup(tris: &[Triangle]) -> RawMesh {
    let mut m = RawMesh::default();
    for t in tris {
        let base = m.vertices.len() as u32;
        m.vertices.extend_from_slice(t);
        m.triangles.push([base, base + 1, base + 2]);
    }
    m
}

/// Binary STL bytes with the given header and f32 triangles (normals zero).
fn binary_bytes(header: &[u8], tris: &[[[f32; 3]; 3]]) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    for (d, s) in b.iter_mut().zip(header) {
        *d = *s;
    }
    b.extend_from_slice(&(tris.len() as u32).to_le_bytes());
    for t in tris {
        for _ in 0..3 {
            b.extend_from_slice(&0f32.to_le_bytes());
        }
        for p in t {
            for x in p {
                b.extend_from_slice(&x.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0, 0]);
    }
    b
}

fn to_f32(t: &Triangle) -> [[f32; 3]; 3] {
    t.map(|p| p.map(|x| x as f32))
}

fn write_bytes(tag: &str, name: &str, bytes: &[u8]) -> PathBuf {
    let p = tmp_file(tag, name);
    std::fs::write(&p, bytes).expect("write");
    p
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Signed volume (divergence theorem): positive for a closed, outward-wound mesh.
fn signed_volume(m: &RawMesh) -> f64 {
    soup(m)
        .iter()
        .map(|[a, b, c]| dot(*a, cross(*b, *c)) / 6.0)
        .sum()
}

fn centroid(t: &Triangle) -> [f64; 3] {
    [
        (t[0][0] + t[1][0] + t[2][0]) / 3.0,
        (t[0][1] + t[1][1] + t[2][1]) / 3.0,
        (t[0][2] + t[1][2] + t[2][2]) / 3.0,
    ]
}

fn total_area(m: &RawMesh) -> f64 {
    soup(m)
        .iter()
        .map(|[a, b, c]| triangle_area(*a, *b, *c))
        .sum()
}

fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tolerance {tol})");
}

// ------------------------------------------------------------------------------------
// Repairs
// ------------------------------------------------------------------------------------

#[test]
fn duplicate_triangles_are_dropped_in_any_order_or_winding() {
    let plate = flat_plate(1.0, 2);
    let mut tris = soup(&plate);
    let t0 = tris[0];
    let t3 = tris[3];
    tris.push(t3); // exact copy
    tris.push([t0[2], t0[1], t0[0]]); // reversed winding
    tris.push([t0[1], t0[2], t0[0]]); // rotated order
    let p = tmp_file("dup", "dup.stl");
    write_binary_stl(&p, &from_soup(&tris), "dup").unwrap();
    let (m, r) = load(&p).unwrap();
    assert_eq!(r.triangles_read, 11);
    assert_eq!(r.duplicates_dropped, 3);
    assert_eq!(r.zero_area_dropped, 0);
    assert_eq!(m.triangles.len(), 8);
    assert_eq!(r.triangles_kept(), 8);
    assert_eq!(m.vertices.len(), 9);
    // The first occurrence is kept, with its winding.
    assert_eq!(soup(&m)[0], t0);
    assert!(r.warnings.iter().any(|w| w.contains("duplicate")));
}

#[test]
fn zero_area_triangles_are_dropped() {
    let mut tris = soup(&flat_plate(1.0, 2));
    tris.push([[0.0, 0.0, 0.0], [0.25, 0.0, 0.0], [0.5, 0.0, 0.0]]); // collinear
    tris.push([[0.5, 0.5, 0.0], [0.5, 0.5, 0.0], [0.0, 0.5, 0.0]]); // repeated corner
    tris.push([[0.1, 0.1, 0.1]; 3]); // a point
    let (m, r) = doctor(&tris, None).unwrap();
    assert_eq!(r.zero_area_dropped, 3);
    assert_eq!(r.duplicates_dropped, 0);
    assert_eq!(m.triangles.len(), 8);
    // Vertices only used by dropped triangles are gone.
    assert_eq!(m.vertices.len(), 9);
    assert!(m.vertices.iter().all(|p| p[2] == 0.0));
}

#[test]
fn near_zero_area_triangle_below_tolerance_squared_is_dropped() {
    let tris = vec![
        [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        // Height 1e-12 over a base of 1: area 5e-13 <= (1e-6)^2 = 1e-12.
        [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, -1e-12, 0.0]],
    ];
    let (m, r) = doctor(&tris, Some(1e-6)).unwrap();
    assert_eq!(r.zero_area_dropped, 1);
    assert_eq!(m.triangles.len(), 1);
}

#[test]
fn plate_written_as_triangle_soup_welds_to_grid_vertices() {
    for n in [1usize, 3, 6] {
        let p = tmp_file("weld", "plate.stl");
        write_binary_stl(&p, &flat_plate(0.2, n), "plate").unwrap();
        let (m, r) = load(&p).unwrap();
        assert_eq!(m.vertices.len(), (n + 1) * (n + 1), "n = {n}");
        assert_eq!(r.vertices_after_weld, (n + 1) * (n + 1));
        assert_eq!(m.triangles.len(), 2 * n * n);
        assert_eq!(r.open_edges, 4 * n, "plate boundary edges");
        assert_eq!(r.non_manifold_edges, 0);
        assert_eq!(r.inconsistent_winding_edges, 0);
        assert!(r.weld_tolerance > 0.0 && r.weld_tolerance < 1e-9);
    }
}

#[test]
fn vertices_within_tolerance_are_welded_in_first_occurrence_order() {
    let n = 4;
    let clean = soup(&flat_plate(1.0, n));
    // Jitter every corner by up to 3e-10 m (deterministic), weld at 1e-9 m.
    let mut k = 0u32;
    let jittered: Vec<Triangle> = clean
        .iter()
        .map(|t| {
            t.map(|p| {
                k = k.wrapping_mul(1_103_515_245).wrapping_add(12345);
                let d = ((k >> 16) % 1000) as f64 / 1000.0 * 3e-10;
                [p[0] + d, p[1] - d, p[2] + d]
            })
        })
        .collect();
    let (m, r) = doctor(&jittered, Some(1e-9)).unwrap();
    assert_eq!(m.vertices.len(), (n + 1) * (n + 1));
    assert!(r.vertices_before_weld > m.vertices.len());
    assert_eq!(m.triangles.len(), 2 * n * n);
    assert_eq!(r.open_edges, 4 * n);
    // First occurrence: the first vertex is the first corner of the first triangle.
    assert_eq!(m.vertices[0], jittered[0][0]);
    assert_eq!(m.triangles[0], [0, 1, 2]);
    // Deterministic.
    let (m2, _) = doctor(&jittered, Some(1e-9)).unwrap();
    assert_eq!(m.vertices, m2.vertices);
    assert_eq!(m.triangles, m2.triangles);
    // Without welding (exact), the jittered corners stay apart.
    let (m3, _) = doctor(&jittered, Some(0.0)).unwrap();
    assert!(m3.vertices.len() > (n + 1) * (n + 1));
}

#[test]
fn open_edges_of_plate_and_closed_cube() {
    let (_, r) = doctor(&soup(&flat_plate(1.0, 5)), None).unwrap();
    assert_eq!(r.open_edges, 20);
    assert!(r.warnings.iter().any(|w| w.contains("open edges")));
    let (m, r) = doctor(&soup(&cube([0.0; 3], 0.5)), None).unwrap();
    assert_eq!(m.triangles.len(), 12);
    assert_eq!(m.vertices.len(), 8);
    assert_eq!(r.open_edges, 0);
    assert_eq!(r.non_manifold_edges, 0);
    assert_eq!(r.inconsistent_winding_edges, 0);
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
}

#[test]
fn non_manifold_edge_is_counted() {
    // Three fins on the edge (0,0,0)-(1,0,0).
    let a = [0.0, 0.0, 0.0];
    let b = [1.0, 0.0, 0.0];
    let tris = vec![
        [a, b, [0.5, 1.0, 0.0]],
        [b, a, [0.5, -1.0, 0.0]],
        [a, b, [0.5, 0.0, 1.0]],
    ];
    let (_, r) = doctor(&tris, None).unwrap();
    assert_eq!(r.non_manifold_edges, 1);
    assert_eq!(r.open_edges, 6);
    assert!(r.warnings.iter().any(|w| w.contains("non-manifold")));
}

#[test]
fn inconsistent_winding_is_detected() {
    // A square split along a-c: [a, b, c] traverses c -> a, [a, c, d] a -> c.
    let a = [0.0, 0.0, 0.0];
    let b = [1.0, 0.0, 0.0];
    let c = [1.0, 1.0, 0.0];
    let d = [0.0, 1.0, 0.0];
    let (_, r) = doctor(&[[a, b, c], [a, c, d]], None).unwrap();
    assert_eq!(r.inconsistent_winding_edges, 0);
    assert!(r.warnings.iter().all(|w| !w.contains("inconsistent")));
    // Flipped second triangle: [a, d, c] traverses c -> a like the first.
    let (_, r) = doctor(&[[a, b, c], [a, d, c]], None).unwrap();
    assert_eq!(r.inconsistent_winding_edges, 1);
    assert_eq!(r.open_edges, 4);
    assert!(r
        .warnings
        .iter()
        .any(|w| w.contains("inconsistent winding")));

    // A cube with one triangle flipped: its three edges disagree with the neighbours.
    let mut cube_soup = soup(&cube([0.0; 3], 1.0));
    let t = cube_soup[5];
    cube_soup[5] = [t[0], t[2], t[1]];
    let (_, r) = doctor(&cube_soup, None).unwrap();
    assert_eq!(r.inconsistent_winding_edges, 3);
    assert_eq!(r.open_edges, 0);
}

// ------------------------------------------------------------------------------------
// Formats
// ------------------------------------------------------------------------------------

#[test]
fn same_mesh_as_ascii_and_binary_gives_identical_raw_mesh() {
    let mesh = hopper(&HopperParams {
        segments: 24,
        ..HopperParams::default()
    });
    let dir = tmp_dir("formats");
    let pa = dir.join("h_ascii.stl");
    let pb = dir.join("h_binary.stl");
    write_ascii_stl(&pa, &mesh, "hopper").unwrap();
    write_binary_stl(&pb, &mesh, "hopper").unwrap();
    let (ma, ra) = load(&pa).unwrap();
    let (mb, rb) = load(&pb).unwrap();
    assert_eq!(ra.format, "ascii");
    assert_eq!(rb.format, "binary");
    assert_eq!(ma.vertices, mb.vertices);
    assert_eq!(ma.triangles, mb.triangles);
    assert_eq!(ma.triangles.len(), mesh.triangles.len());
    assert_eq!(ma.vertices.len(), mesh.vertices.len());
    assert_eq!(ra.open_edges, 48);
    // And, triangle by triangle, equal to the generated mesh at f32 precision.
    for (t, u) in soup(&ma).iter().zip(soup(&mesh)) {
        for k in 0..3 {
            for a in 0..3 {
                assert_eq!(t[k][a], (u[k][a] as f32) as f64);
            }
        }
    }
}

#[test]
fn binary_file_whose_header_starts_with_solid_is_read_as_binary() {
    let tris: Vec<[[f32; 3]; 3]> = soup(&cube([0.0; 3], 0.5)).iter().map(to_f32).collect();
    let bytes = binary_bytes(b"solid exported by some CAD tool\n", &tris);
    let p = write_bytes("solidheader", "cube.stl", &bytes);
    let (m, r) = load(&p).unwrap();
    assert_eq!(r.format, "binary");
    assert_eq!(m.triangles.len(), 12);
    assert_eq!(r.open_edges, 0);
}

#[test]
fn ascii_with_uppercase_keywords_bare_solid_and_two_solids() {
    let text = "\
SOLID
  FACET NORMAL 0 0 1
    OUTER LOOP
      VERTEX 0 0 0
      VERTEX 1 0 0
      VERTEX 1 1 0
    ENDLOOP
  ENDFACET
ENDSOLID
solid second part
facet normal 0 0 0
outer loop
vertex 0 0 0
vertex 1 1 0
vertex 0 1 0
endloop
endfacet
  Facet Normal 0 0 1 OuterLoop_is_not_allowed_here_so_this_solid_ends_below
";
    // The last line is invalid: an error names its line.
    let p = write_bytes("ascii", "bad.stl", text.as_bytes());
    let msg = error_text(load(&p));
    assert!(msg.contains("line 18"), "{msg}");

    let good = text.replace(
        "  Facet Normal 0 0 1 OuterLoop_is_not_allowed_here_so_this_solid_ends_below\n",
        "endsolid second part\n",
    );
    let p = write_bytes("ascii", "two.stl", good.as_bytes());
    let (m, r) = load(&p).unwrap();
    assert_eq!(r.format, "ascii");
    assert_eq!(r.triangles_read, 2, "both solids are read");
    assert_eq!(m.vertices.len(), 4);
    assert_eq!(r.open_edges, 4);
    assert_eq!(r.inconsistent_winding_edges, 0);
}

#[test]
fn ascii_variants_one_line_facets_and_bom() {
    let text = "\u{feff}solid x\nfacet normal 0 0 1 outer loop vertex 0 0 0 vertex 1 0 0 \
                vertex 0 1 0 endloop endfacet\nendsolid x";
    let p = write_bytes("ascii", "oneline.stl", text.as_bytes());
    let (m, r) = load(&p).unwrap();
    assert_eq!(r.format, "ascii");
    assert_eq!(m.triangles.len(), 1);
    assert_eq!(m.vertices[1], [1.0, 0.0, 0.0]);

    // Everything on one line, two solids; then old Mac `\r` line endings; then CRLF.
    let facet = "facet normal 0 0 1 outer loop vertex 0 0 0 vertex 1 0 0 vertex 0 1 0 \
                 endloop endfacet";
    let facet2 = "facet normal 0 0 1 outer loop vertex 1 0 0 vertex 1 1 0 vertex 0 1 0 \
                  endloop endfacet";
    let one_line = format!("solid a {facet} endsolid a solid b {facet2} endsolid b");
    let lines = format!("solid a\n{facet}\nendsolid a\nsolid b\n{facet2}\nendsolid b\n");
    let cr = lines.replace('\n', "\r");
    let crlf = lines.replace('\n', "\r\n");
    for (k, text) in [one_line, cr, crlf].iter().enumerate() {
        let p = write_bytes("ascii", &format!("layout{k}.stl"), text.as_bytes());
        let (m, r) = load(&p).unwrap_or_else(|e| panic!("layout {k}: {e}"));
        assert_eq!(r.triangles_read, 2, "layout {k}");
        assert_eq!(m.vertices.len(), 4, "layout {k}");
        assert_eq!(r.inconsistent_winding_edges, 0);
    }
}

#[test]
fn ascii_errors_name_the_problem_and_line() {
    let cases: &[(&str, &str)] = &[
        (
            "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nvertex 1 1 0\nendloop\nendfacet\nendsolid s\n",
            "4 vertices",
        ),
        (
            "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 x 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid s\n",
            "line 5",
        ),
        (
            "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n",
            "endsolid",
        ),
        (
            "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0",
            "truncated",
        ),
        ("solid s\nendsolid s\n", "no triangles"),
        ("solid", "endsolid"),
    ];
    for (i, (text, expect)) in cases.iter().enumerate() {
        let p = write_bytes("asciierr", &format!("e{i}.stl"), text.as_bytes());
        let msg = error_text(load(&p));
        assert!(
            msg.contains(expect),
            "case {i}: `{msg}` should contain `{expect}`"
        );
        assert!(msg.contains(&format!("e{i}.stl")), "names the file: {msg}");
    }
}

// ------------------------------------------------------------------------------------
// Bad files
// ------------------------------------------------------------------------------------

#[test]
fn truncated_binary_is_an_error() {
    let dir = tmp_dir("trunc");
    let full = dir.join("cube.stl");
    write_binary_stl(&full, &cube([0.0; 3], 0.5), "cube").unwrap();
    let bytes = std::fs::read(&full).unwrap();
    assert_eq!(bytes.len(), 84 + 50 * 12);
    for cut in [1usize, 10, 49, 50, 51, 599] {
        let p = dir.join(format!("cut{cut}.stl"));
        std::fs::write(&p, &bytes[..bytes.len() - cut]).unwrap();
        let msg = error_text(load(&p));
        assert!(msg.contains("declares 12 triangles"), "{msg}");
        assert!(
            msg.contains(&format!("{} bytes", bytes.len() - cut)),
            "{msg}"
        );
    }
    // Trailing bytes are an error too.
    let mut longer = bytes.clone();
    longer.extend_from_slice(&[1, 2, 3]);
    let p = dir.join("long.stl");
    std::fs::write(&p, &longer).unwrap();
    error_text(load(&p));
    // A truncated binary whose header starts with "solid".
    let tris: Vec<[[f32; 3]; 3]> = soup(&cube([0.0; 3], 0.5)).iter().map(to_f32).collect();
    let mut b = binary_bytes(b"solid cube", &tris);
    b.truncate(b.len() - 20);
    let p = dir.join("solidcut.stl");
    std::fs::write(&p, &b).unwrap();
    let msg = error_text(load(&p));
    assert!(msg.contains("binary"), "{msg}");
    // Shorter than a binary header.
    let p = dir.join("short.stl");
    std::fs::write(&p, &bytes[..40]).unwrap();
    let msg = error_text(load(&p));
    assert!(msg.contains("too short"), "{msg}");
}

#[test]
fn random_garbage_bytes_are_an_error_never_a_panic() {
    let dir = tmp_dir("garbage");
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for case in 0..40 {
        let len = match case {
            0 => 1,
            1 => 83,
            2 => 84,
            _ => (next() % 3000) as usize + 1,
        };
        let mut bytes: Vec<u8> = (0..len).map(|_| next() as u8).collect();
        if case % 5 == 0 {
            // Starts like ASCII STL, continues as garbage.
            let prefix = b"solid junk\n";
            for (d, s) in bytes.iter_mut().zip(prefix) {
                *d = *s;
            }
        }
        let p = dir.join(format!("g{case}.stl"));
        std::fs::write(&p, &bytes).unwrap();
        // Random 4-byte counts essentially never match the size; if one did, the
        // result may be a mesh. Either way there is no panic.
        let declared = bytes
            .get(80..84)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as u64);
        let binary_size = declared.is_some_and(|n| 84 + 50 * n == len as u64);
        let r = load(&p);
        if !binary_size {
            error_text(r);
        }
    }
    // Garbage of a matching binary size is read; NaN/inf would be reported.
    let mut bytes = vec![0u8; 84 + 50 * 3];
    bytes[80..84].copy_from_slice(&3u32.to_le_bytes());
    for b in bytes.iter_mut().skip(84) {
        *b = next() as u8;
    }
    let p = dir.join("sized.stl");
    std::fs::write(&p, &bytes).unwrap();
    let _ = load(&p);
}

#[test]
fn empty_file_and_zero_triangles_are_errors() {
    let p = write_bytes("empty", "empty.stl", b"");
    let msg = error_text(load(&p));
    assert!(msg.contains("empty"), "{msg}");
    let p = write_bytes("empty", "zero.stl", &binary_bytes(b"nothing", &[]));
    let msg = error_text(load(&p));
    assert!(msg.contains("0 triangles"), "{msg}");
    let p = write_bytes("empty", "blank.stl", b"   \n\n");
    error_text(load(&p));
    // Only degenerate triangles: nothing left.
    let p = write_bytes(
        "empty",
        "degenerate.stl",
        &binary_bytes(b"x", &[[[1.0, 1.0, 1.0]; 3], [[0.0; 3]; 3]]),
    );
    let msg = error_text(load(&p));
    assert!(msg.contains("zero area"), "{msg}");
    // A missing file is an I/O error.
    let r = load(Path::new("/nonexistent/thermogran/none.stl"));
    assert!(matches!(r, Err(MeshError::Io { .. })));
}

#[test]
fn non_finite_coordinates_are_errors_naming_the_triangle() {
    let mut tris: Vec<[[f32; 3]; 3]> = soup(&flat_plate(1.0, 2)).iter().map(to_f32).collect();
    tris[5][1][2] = f32::NAN;
    let p = write_bytes("nan", "nan.stl", &binary_bytes(b"nan", &tris));
    let msg = error_text(load(&p));
    assert!(msg.contains("triangle 5"), "{msg}");
    assert!(msg.contains("vertex 1"), "{msg}");
    tris[5][1][2] = 0.0;
    tris[2][0][0] = f32::INFINITY;
    let p = write_bytes("nan", "inf.stl", &binary_bytes(b"inf", &tris));
    let msg = error_text(load(&p));
    assert!(msg.contains("triangle 2"), "{msg}");

    let text =
        "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n\
                endloop\nendfacet\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex NaN 0 0\n\
                vertex 0 1 0\nendloop\nendfacet\nendsolid s\n";
    let p = write_bytes("nan", "nan_ascii.stl", text.as_bytes());
    let msg = error_text(load(&p));
    assert!(msg.contains("triangle 1"), "{msg}");
    assert!(msg.contains("line 12"), "{msg}");
    // Overflowing f32 ("1e40") is infinite: an error as well.
    let p = write_bytes(
        "nan",
        "big_ascii.stl",
        text.replace("NaN", "1e40").as_bytes(),
    );
    let msg = error_text(load(&p));
    assert!(msg.contains("non-finite"), "{msg}");
}

#[test]
fn negative_zero_welds_with_zero() {
    let a = [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]];
    let b = [[-0.0f32, -0.0, -0.0], [1.0, 1.0, -0.0], [-0.0, 1.0, 0.0]];
    let p = write_bytes("negzero", "nz.stl", &binary_bytes(b"nz", &[a, b]));
    for tol in [None, Some(0.0)] {
        let opts = LoadOptions {
            weld_tolerance: tol,
            ..LoadOptions::default()
        };
        let (m, r) = load_stl(&p, &opts).unwrap();
        assert_eq!(m.vertices.len(), 4, "tolerance {tol:?}");
        assert_eq!(r.open_edges, 4);
        assert!(
            m.vertices
                .iter()
                .flatten()
                .all(|x| !(x.is_sign_negative() && *x == 0.0)),
            "no -0.0 left: {:?}",
            m.vertices
        );
    }
}

// ------------------------------------------------------------------------------------
// Transformations and units
// ------------------------------------------------------------------------------------

#[test]
fn scale_rotate_translate_are_applied_in_order() {
    let tri = [[[1.0f32, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]]];
    let p = write_bytes("xf", "tri.stl", &binary_bytes(b"t", &tri));
    // scale 2, rotate 90° about z, translate (1, 2, 3):
    // (x, y, z) -> (-2y + 1, 2x + 2, 2z + 3).
    let opts = LoadOptions {
        scale: 2.0,
        rotate: Some(([0.0, 0.0, 5.0], 90.0)),
        translate: [1.0, 2.0, 3.0],
        weld_tolerance: None,
    };
    let (m, _) = load_stl(&p, &opts).unwrap();
    assert_eq!(m.vertices[0], [1.0, 4.0, 3.0]);
    assert_eq!(m.vertices[1], [-3.0, 2.0, 3.0]);
    assert_eq!(m.vertices[2], [1.0, 2.0, 9.0]);

    // 120° about (1, 1, 1) permutes the axes: (x, y, z) -> (z, x, y).
    let opts = LoadOptions {
        scale: 1.0,
        rotate: Some(([1.0, 1.0, 1.0], 120.0)),
        translate: [0.0; 3],
        weld_tolerance: None,
    };
    let (m, _) = load_stl(&p, &opts).unwrap();
    let expect = [[0.0, 1.0, 0.0], [0.0, 0.0, 2.0], [3.0, 0.0, 0.0]];
    for (v, e) in m.vertices.iter().zip(expect) {
        for a in 0..3 {
            assert_close(v[a], e[a], 1e-14, "rotated vertex");
        }
    }

    // An arbitrary rotation against Rodrigues written out here.
    let axis = [0.3f64, -0.5, 0.8];
    let deg = 37.0f64;
    let opts = LoadOptions {
        scale: 0.5,
        rotate: Some((axis, deg)),
        translate: [0.1, 0.2, 0.3],
        weld_tolerance: None,
    };
    let (m, _) = load_stl(&p, &opts).unwrap();
    let l = dot(axis, axis).sqrt();
    let k = axis.map(|x| x / l);
    let (s, c) = deg.to_radians().sin_cos();
    let v = [0.0, 2.0 * 0.5, 0.0];
    let kv = cross(k, v);
    let kd = dot(k, v);
    let want: Vec<f64> = (0..3)
        .map(|a| v[a] * c + kv[a] * s + k[a] * kd * (1.0 - c) + [0.1, 0.2, 0.3][a])
        .collect();
    for (got, want) in m.vertices[1].iter().zip(&want) {
        assert_close(*got, *want, 1e-14, "Rodrigues");
    }
}

#[test]
fn bad_transform_options_are_errors() {
    let tri = [[[1.0f32, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]]];
    let p = write_bytes("xfbad", "tri.stl", &binary_bytes(b"t", &tri));
    let bad = [
        (
            LoadOptions {
                rotate: Some(([0.0; 3], 45.0)),
                ..LoadOptions::default()
            },
            "zero length",
        ),
        (
            LoadOptions {
                scale: 0.0,
                ..LoadOptions::default()
            },
            "scale",
        ),
        (
            LoadOptions {
                scale: -1.0,
                ..LoadOptions::default()
            },
            "scale",
        ),
        (
            LoadOptions {
                scale: f64::NAN,
                ..LoadOptions::default()
            },
            "scale",
        ),
        (
            LoadOptions {
                translate: [0.0, f64::INFINITY, 0.0],
                ..LoadOptions::default()
            },
            "translate",
        ),
        (
            LoadOptions {
                rotate: Some(([0.0, 0.0, 1.0], f64::NAN)),
                ..LoadOptions::default()
            },
            "rotate",
        ),
        (
            LoadOptions {
                weld_tolerance: Some(-1.0),
                ..LoadOptions::default()
            },
            "tolerance",
        ),
        (
            LoadOptions {
                scale: 1e308,
                ..LoadOptions::default()
            },
            "not finite",
        ),
    ];
    for (i, (opts, expect)) in bad.iter().enumerate() {
        let msg = error_text(load_stl(&p, opts));
        assert!(
            msg.contains(expect),
            "case {i}: `{msg}` should contain `{expect}`"
        );
    }
}

#[test]
fn millimetre_mesh_gives_a_unit_warning_and_scale_fixes_it() {
    let p = tmp_file("units", "big_cube.stl");
    write_binary_stl(&p, &cube([0.0; 3], 500.0), "mm cube").unwrap();
    let (_, r) = load(&p).unwrap();
    assert_eq!(r.bbox_max, [500.0; 3]);
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("millimetres") && w.contains("scale = 0.001")),
        "{:?}",
        r.warnings
    );
    let (_, r) = load_stl(
        &p,
        &LoadOptions {
            scale: 0.001,
            ..LoadOptions::default()
        },
    )
    .unwrap();
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    for a in 0..3 {
        assert_close(r.bbox_min[a], -0.5, 1e-12, "scaled bbox");
        assert_close(r.bbox_max[a], 0.5, 1e-12, "scaled bbox");
    }
}

#[test]
fn report_text_and_mesh_info() {
    let p = tmp_file("info", "plate.stl");
    write_binary_stl(&p, &flat_plate(0.1, 2), "plate").unwrap();
    let text = mesh_info(&p).unwrap();
    for want in [
        "plate.stl",
        "binary",
        "triangles read:    8",
        "9 after weld",
        "8 open",
        "bbox min (m):      (-0.050000, -0.050000, 0.000000)",
        "open edges",
    ] {
        assert!(text.contains(want), "`{want}` missing in:\n{text}");
    }
    let (_, r) = load(&p).unwrap();
    assert_eq!(r.to_string(), text);
    assert_eq!(r.file, p);
    // A failure is an error, not a report.
    let q = write_bytes("info", "bad.stl", b"hello");
    assert!(mesh_info(&q).is_err());
}

#[test]
fn binary_writer_header_and_normals() {
    let p = tmp_file("writer", "plate.stl");
    write_binary_stl(&p, &flat_plate(1.0, 1), "solid-looking name").unwrap();
    let b = std::fs::read(&p).unwrap();
    assert_eq!(b.len(), 84 + 100);
    assert!(!b.starts_with(b"solid"));
    assert_eq!(u32::from_le_bytes([b[80], b[81], b[82], b[83]]), 2);
    // Normal of the first triangle is +z.
    let f = |o: usize| f32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
    assert_eq!([f(84), f(88), f(92)], [0.0, 0.0, 1.0]);
    // An index past the vertices is an I/O error, not a panic.
    let broken = RawMesh {
        vertices: vec![[0.0; 3]],
        triangles: vec![[0, 1, 2]],
    };
    assert!(write_binary_stl(&p, &broken, "x").is_err());
    assert!(write_ascii_stl(&p, &broken, "x").is_err());
}

// ------------------------------------------------------------------------------------
// Generators
// ------------------------------------------------------------------------------------

#[test]
fn generator_flat_plate() {
    let m = flat_plate(2.0, 1);
    assert_eq!(m.triangles.len(), 2);
    assert_eq!(m.vertices.len(), 4);
    for n in [1usize, 2, 5] {
        let m = flat_plate(0.3, n);
        assert_eq!(m.triangles.len(), 2 * n * n);
        assert_eq!(m.vertices.len(), (n + 1) * (n + 1));
        assert!(m
            .vertices
            .iter()
            .all(|p| p[2] == 0.0 && p[0].abs() <= 0.15 && p[1].abs() <= 0.15));
        assert_close(total_area(&m), 0.09, 1e-15, "plate area");
        for t in soup(&m) {
            assert_eq!(triangle_normal(t[0], t[1], t[2]), [0.0, 0.0, 1.0]);
        }
        let s = edge_stats(&m.triangles);
        assert_eq!(s.open, 4 * n);
        assert_eq!(s.inconsistent_winding, 0);
        assert_eq!(s.non_manifold, 0);
    }
    // Both diagonal directions appear.
    let m = flat_plate(1.0, 2);
    let mut dirs = std::collections::HashSet::new();
    for t in soup(&m) {
        for k in 0..3 {
            let d = sub(t[(k + 1) % 3], t[k]);
            if d[0] != 0.0 && d[1] != 0.0 {
                dirs.insert((d[0] * d[1]).signum() as i32);
            }
        }
    }
    assert_eq!(dirs.len(), 2, "diagonals in both directions");
}

#[test]
fn generator_box_open_top() {
    let (min, max) = ([-0.1, -0.2, 0.0], [0.1, 0.2, 0.3]);
    for n in [1usize, 3] {
        let m = box_open_top(min, max, n);
        assert_eq!(m.triangles.len(), 10 * n * n);
        let s = edge_stats(&m.triangles);
        assert_eq!(s.open, 4 * n, "rim");
        assert_eq!(s.non_manifold, 0);
        assert_eq!(s.inconsistent_winding, 0);
        // Every vertex is on the floor or a side wall, and nothing is above the rim.
        for p in &m.vertices {
            let on = p[2] == min[2]
                || p[0] == min[0]
                || p[0] == max[0]
                || p[1] == min[1]
                || p[1] == max[1];
            assert!(on && p[2] <= max[2], "{p:?}");
        }
        // Outward: each normal points away from the box centre.
        let c = [0.0, 0.0, 0.15];
        for t in soup(&m) {
            let nrm = triangle_normal(t[0], t[1], t[2]);
            assert!(dot(nrm, sub(centroid(&t), c)) > 0.0);
        }
        // Same result through the doctor (already welded).
        let (w, r) = doctor(&soup(&m), None).unwrap();
        assert_eq!(w.vertices.len(), m.vertices.len());
        assert_eq!(r.open_edges, 4 * n);
    }
}

#[test]
fn generator_cube_is_closed_and_outward() {
    let m = cube([1.0, 2.0, 3.0], 0.25);
    assert_eq!(m.triangles.len(), 12);
    assert_eq!(m.vertices.len(), 8);
    let s = edge_stats(&m.triangles);
    assert_eq!((s.open, s.non_manifold, s.inconsistent_winding), (0, 0, 0));
    assert_eq!(s.edges, 18);
    for p in &m.vertices {
        assert!((p[0] - 1.0).abs() == 0.25 && (p[1] - 2.0).abs() == 0.25);
        assert!((p[2] - 3.0).abs() == 0.25);
    }
    assert_close(signed_volume(&m), 0.125, 1e-14, "cube volume");
}

#[test]
fn generator_hopper_on_the_analytic_surface() {
    let p = HopperParams::default();
    assert_close(
        p.cone_top_z(),
        0.04 / 30f64.to_radians().tan(),
        1e-15,
        "cone top",
    );
    assert!((p.cone_top_z() - 0.069).abs() < 5e-4);
    let m = hopper(&p);
    let rings = p.cone_rings + p.cylinder_rings;
    assert_eq!(m.triangles.len(), 2 * p.segments * rings);
    assert_eq!(m.vertices.len(), p.segments * (rings + 1));
    let s = edge_stats(&m.triangles);
    assert_eq!(s.open, 2 * p.segments, "outlet and top rims");
    assert_eq!((s.non_manifold, s.inconsistent_winding), (0, 0));
    let mut outlet = 0;
    for v in &m.vertices {
        let rho = (v[0] * v[0] + v[1] * v[1]).sqrt();
        assert!(v[2] >= 0.0 && v[2] <= 0.2);
        assert_close(rho, p.radius_at(v[2]), 1e-15, "hopper radius");
        if v[2] == 0.0 {
            assert_close(rho, 0.01, 1e-15, "outlet radius");
            outlet += 1;
        }
    }
    assert_eq!(outlet, p.segments);
    let top = m.vertices.iter().filter(|v| v[2] == 0.2).count();
    assert_eq!(top, p.segments);
    // Normals point away from the axis (outward), and down on the cone.
    for t in soup(&m) {
        let n = triangle_normal(t[0], t[1], t[2]);
        let c = centroid(&t);
        assert!(n[0] * c[0] + n[1] * c[1] > 0.0);
        if c[2] < p.cone_top_z() {
            assert!(n[2] < 0.0);
            // A flat facet of the cone: its slope is the cone's, reduced by the chord
            // (tan α' = tan α · cos(π / segments)).
            let alpha = (30f64.to_radians().tan() * (PI / p.segments as f64).cos()).atan();
            assert_close(-n[2], alpha.sin(), 1e-12, "cone facet slope");
        } else {
            assert!(n[2].abs() < 1e-12);
        }
    }
}

#[test]
fn generator_gate() {
    let m = gate(0.02, -0.001, 64);
    assert_eq!(m.triangles.len(), 64);
    assert_eq!(m.vertices.len(), 65);
    let s = edge_stats(&m.triangles);
    assert_eq!((s.open, s.non_manifold, s.inconsistent_winding), (64, 0, 0));
    let rim = m
        .vertices
        .iter()
        .filter(|v| {
            assert_eq!(v[2], -0.001);
            let rho = (v[0] * v[0] + v[1] * v[1]).sqrt();
            assert!(rho <= 0.02 + 1e-15);
            (rho - 0.02).abs() < 1e-15
        })
        .count();
    assert_eq!(rim, 64);
    for t in soup(&m) {
        let n = triangle_normal(t[0], t[1], t[2]);
        assert_close(n[2], 1.0, 1e-12, "gate normal +z");
    }
    // Larger than the outlet, below it.
    let project = project_gate();
    let (lo, hi) = bounding_box(project.vertices.iter().copied()).unwrap();
    assert!(hi[0] > HopperParams::default().outlet_radius && lo[2] < 0.0);
}

#[test]
fn generator_drum_is_closed_on_the_cylinder_and_caps() {
    let (r, l, seg, ax) = (0.1, 0.05, 96, 5);
    let m = drum(r, l, seg, ax);
    assert_eq!(m.triangles.len(), 2 * seg * ax + 2 * seg);
    assert_eq!(m.vertices.len(), seg * (ax + 1) + 2);
    let s = edge_stats(&m.triangles);
    assert_eq!((s.open, s.non_manifold, s.inconsistent_winding), (0, 0, 0));
    for v in &m.vertices {
        let rho = (v[0] * v[0] + v[2] * v[2]).sqrt();
        let on_cylinder = (rho - r).abs() < 1e-15 && v[1].abs() <= 0.5 * l;
        let on_cap = v[1].abs() == 0.5 * l && rho <= r + 1e-15;
        assert!(on_cylinder || on_cap, "{v:?}");
    }
    // Outward winding: the signed volume is the polygonal prism's volume.
    let polygon = 0.5 * seg as f64 * r * r * (2.0 * std::f64::consts::PI / seg as f64).sin();
    assert_close(signed_volume(&m), polygon * l, 1e-15, "drum volume");
    // Axis along y, centred at the origin.
    let (lo, hi) = bounding_box(m.vertices.iter().copied()).unwrap();
    assert_eq!([lo[1], hi[1]], [-0.025, 0.025]);
    assert_eq!([lo[0], hi[0], lo[2], hi[2]], [-0.1, 0.1, -0.1, 0.1]);
}

#[test]
fn project_meshes_are_written_loaded_and_committed() {
    let dir = tmp_dir("project");
    let paths = write_project_meshes(&dir).unwrap();
    let names: Vec<_> = paths
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().to_string())
        .collect();
    assert_eq!(names, ["hopper.stl", "hopper_gate.stl", "drum.stl"]);
    let expect = [
        (hopper(&HopperParams::default()), 128usize),
        (project_gate(), 64),
        (project_drum(), 0),
    ];
    for (p, (gen, open)) in paths.iter().zip(&expect) {
        let (m, r) = load(p).unwrap();
        assert_eq!(r.format, "binary");
        assert_eq!(m.triangles.len(), gen.triangles.len(), "{}", p.display());
        assert_eq!(m.vertices.len(), gen.vertices.len(), "{}", p.display());
        assert_eq!(r.open_edges, *open, "{}", p.display());
        assert_eq!(r.zero_area_dropped + r.duplicates_dropped, 0);
        assert_eq!(r.inconsistent_winding_edges, 0);
        // The committed copy in meshes/ is byte-identical (reproducible generators).
        let committed = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("meshes")
            .join(p.file_name().unwrap());
        let a = std::fs::read(p).unwrap();
        let b =
            std::fs::read(&committed).unwrap_or_else(|e| panic!("{}: {e}", committed.display()));
        assert!(a == b, "{} differs from the generator", committed.display());
    }
    // Hopper bounding box: radius 0.05, z from 0 to 0.2.
    let (_, r) = load(&paths[0]).unwrap();
    assert_close(r.bbox_max[2], 0.2, 1e-7, "hopper top");
    assert_eq!(r.bbox_min[2], 0.0);
    assert_close(r.bbox_max[0], 0.05, 1e-7, "hopper radius");
}

#[test]
fn mutated_valid_files_never_panic() {
    // Every truncation and many byte flips of a valid ASCII and a valid binary file
    // give either a mesh or an error.
    let dir = tmp_dir("mutate");
    let cube_mesh = cube([0.0; 3], 0.5);
    let pa = dir.join("a.stl");
    let pb = dir.join("b.stl");
    write_ascii_stl(&pa, &cube_mesh, "cube").unwrap();
    write_binary_stl(&pb, &cube_mesh, "cube").unwrap();
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let q = dir.join("m.stl");
    for src in [&pa, &pb] {
        let bytes = std::fs::read(src).unwrap();
        // Truncating loses data or the `endsolid` keyword, unless it only shortens
        // the name after the final `endsolid`.
        let complete = bytes
            .windows(8)
            .rposition(|w| w == b"endsolid")
            .map_or(bytes.len(), |i| i + 8);
        for cut in (0..bytes.len()).step_by(7) {
            std::fs::write(&q, &bytes[..cut]).unwrap();
            let r = load(&q);
            if cut < complete {
                assert!(r.is_err(), "truncated at {cut} of {}", bytes.len());
            }
        }
        for _ in 0..300 {
            let mut b = bytes.clone();
            for _ in 0..1 + next() % 4 {
                let i = (next() as usize) % b.len();
                b[i] = next() as u8;
            }
            std::fs::write(&q, &b).unwrap();
            let _ = load(&q);
        }
    }
}
