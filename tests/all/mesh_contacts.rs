//! One contact per smooth patch (docs/physics.md#mesh-contacts): a fine flat mesh behaves
//! exactly like a plane of two triangles; convex edges and corners give one contact, a
//! concave valley one per face.

use crate::common::*;
use thermogran::contact::wall::sphere_mesh_contacts;
use thermogran::laws::V3;
use thermogran::mesh::generate::{cube, flat_plate};
use thermogran::mesh::import::{write_binary_stl, RawMesh};
use thermogran::mesh::motion::Motion;
use thermogran::mesh::wall::WallMesh;

fn rolling_case(n: usize, dir: &std::path::Path) -> thermogran::sim::Simulation {
    let plate = flat_plate(0.2, n);
    write_binary_stl(&dir.join(format!("plate{n}.stl")), &plate, "plate").unwrap();
    let text = format!(
        "version = 1\n[simulation]\nend_time = 0.2\ntimestep = 2e-6\ngravity = [0.0, 0.0, -9.81]\ndomain = {{ min = [-0.2, -0.2, -0.1], max = [0.2, 0.2, 0.2] }}\n{m}{w}{i}{ii}\
         [[mesh]]\nid = \"plate\"\nfile = \"plate{n}.stl\"\nmaterial = \"w\"\n\
         [[particle]]\nposition = [-0.0613, -0.0371, 0.0051]\nvelocity = [0.9, 0.37, -0.2]\nomega = [0.0, 0.0, 3.0]\nradius = 0.005\nmaterial = \"m\"\n",
        m = material("m", 1e7, 0.3, 2500.0),
        w = material("w", 1e7, 0.3, 7800.0),
        i = interaction("m", "w", 0.5, 0.3),
        ii = interaction("m", "m", 0.5, 0.3),
    );
    sim_in(dir, &text)
}

#[test]
fn fine_flat_mesh_equals_two_triangle_plane() {
    // A sphere dropped with spin, bouncing, then sliding and rolling across a 0.2 m plate:
    // the 40×40 mesh (3200 triangles, crossing edges and both diagonals) against 2 triangles.
    let dir = scratch("plane");
    let mut coarse = rolling_case(1, &dir);
    let mut fine = rolling_case(40, &dir);
    let mut max_rel: f64 = 0.0;
    let mut contact_steps = 0;
    while coarse.time() < coarse.end_time() {
        coarse.step().unwrap();
        fine.step().unwrap();
        let (a, b) = (coarse.particles(), fine.particles());
        for (x, y) in [(a.x[0], b.x[0]), (a.v[0], b.v[0]), (a.omega[0], b.omega[0])] {
            let scale = x.norm().max(1e-3);
            max_rel = max_rel.max((x - y).norm() / scale);
        }
        let nc = fine.quantity("wall_contacts").unwrap();
        assert!(
            nc <= 1.0,
            "two contacts from one flat patch at t = {}",
            fine.time()
        );
        contact_steps += nc as usize;
    }
    let p = fine.particles();
    // it really rolled and slid across many triangles (5 mm each)
    assert!(
        (p.x[0] - V3::new(-0.0613, -0.0371, 0.0051)).norm() > 0.05,
        "moved {:?}",
        p.x[0]
    );
    assert!(
        contact_steps > 10_000,
        "in contact for {contact_steps} steps"
    );
    assert!(max_rel < 1e-9, "trajectories differ by {max_rel:e}");
}

fn wall(raw: &RawMesh) -> WallMesh {
    WallMesh::new("w".into(), 0, raw, 0.25, Motion::default()).unwrap()
}

fn contacts(m: &WallMesh, c: V3, r: f64) -> usize {
    let cands: Vec<u32> = (0..m.triangle_count() as u32).collect();
    let (mut raw, mut out) = (Vec::new(), Vec::new());
    sphere_mesh_contacts(m, &c, r, &cands, &mut raw, &mut out);
    out.len()
}

/// Two squares (4 triangles) meeting at the x axis with dihedral angle set by their normals.
fn fold(angle_deg: f64) -> RawMesh {
    let a = angle_deg.to_radians();
    let d = [0.0, a.cos(), a.sin()];
    let vertices = vec![
        [-1.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, -1.0, 0.0],
        [-1.0, -1.0, 0.0],
        [1.0, d[1], d[2]],
        [-1.0, d[1], d[2]],
    ];
    RawMesh {
        vertices,
        triangles: vec![[0, 1, 2], [0, 2, 3], [1, 0, 5], [1, 5, 4]],
    }
}

#[test]
fn convex_edge_one_contact_concave_valley_two() {
    // Convex ridge: both faces fall away from the edge (a roof, faces at −30° and 210° ≡ fold(−150°)).
    let roof = wall(&RawMesh {
        vertices: vec![
            [-1.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, -1.0, -0.5],
            [-1.0, -1.0, -0.5],
            [1.0, 1.0, -0.5],
            [-1.0, 1.0, -0.5],
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3], [1, 0, 5], [1, 5, 4]],
    });
    for y in [-0.05, -0.01, 0.0, 0.01, 0.05] {
        assert_eq!(
            contacts(&roof, V3::new(0.3, y, 0.08), 0.1),
            1,
            "on the ridge at y = {y}"
        );
    }
    // Concave 90° valley: floor z = 0 (y < 0) and wall y = 0 … rotated: floor y∈[-1,0], wall z up.
    let valley = wall(&fold(90.0));
    assert_eq!(contacts(&valley, V3::new(0.2, -0.08, 0.08), 0.1), 2);
    // a sphere on the floor far from the wall: one
    assert_eq!(contacts(&valley, V3::new(0.2, -0.5, 0.08), 0.1), 1);
    // exactly above the internal diagonal of the floor square: still one
    assert_eq!(contacts(&valley, V3::new(0.0, -0.5, 0.09), 0.1), 1);
}

#[test]
fn cube_corner_and_edge_one_contact() {
    let c = wall(&cube([0.0, 0.0, 0.0], 0.5));
    let r = 0.1;
    let s = 0.5 + 0.05;
    assert_eq!(contacts(&c, V3::new(s, s, s), r), 1, "corner");
    assert_eq!(contacts(&c, V3::new(0.2, s, s), r), 1, "edge");
    assert_eq!(
        contacts(&c, V3::new(0.1, 0.1, 0.55), r),
        1,
        "face near the face diagonal"
    );
    assert_eq!(
        contacts(&c, V3::new(0.0, 0.0, 0.55), r),
        1,
        "face centre (on the diagonal)"
    );
}

#[test]
fn fan_vertex_gives_one_contact() {
    // 32 triangles around a vertex, flat: one contact from the patch when above the vertex
    let n = 32;
    let mut vertices = vec![[0.0, 0.0, 0.0]];
    for k in 0..n {
        let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
        vertices.push([a.cos(), a.sin(), 0.0]);
    }
    let triangles = (0..n)
        .map(|k| [0, 1 + k as u32, 1 + ((k + 1) % n) as u32])
        .collect();
    let fan = wall(&RawMesh {
        vertices,
        triangles,
    });
    assert_eq!(contacts(&fan, V3::new(0.0, 0.0, 0.05), 0.1), 1);
    assert_eq!(contacts(&fan, V3::new(0.01, 0.002, 0.05), 0.1), 1);
}
