//! `thermogran plot`: the status time series as panels whose pixels show the run's
//! history: free fall read off the kinetic-energy panel, the removed mass stepping from 0
//! to the spheres' total mass, both temperature lines, the labels.

use thermogran::post::plot::{render_plot, PanelInfo, LINE_COLOURS};

const G: f64 = 9.81;
const DENSITY: f64 = 2500.0;

/// Ten spheres dropped from rest at different heights, far apart, fall through the floor
/// at z = -0.1 m one after the other (t = sqrt(2 (z0 + 0.1) / g): 0.143 s to 0.197 s).
fn falling_spheres() -> String {
    let mut t = format!(
        "version = 1\n[simulation]\nend_time = 0.3\ngravity = [0.0, 0.0, -{G}]\n\
         domain = {{ min = [-0.5, -0.5, -0.1], max = [0.5, 0.5, 0.5] }}\n\
         [[material]]\nname = \"glass\"\nyoungsModulus = 5.0e6\npoissonsRatio = 0.3\n\
         density = {DENSITY}\nthermalConductivity = 1.0\nthermalCapacity = 840.0\n\
         electricalResistivity = 1.0e12\n\
         [[interaction]]\nmaterials = [\"glass\", \"glass\"]\ncoefficientRestitution = 0.5\n\
         coefficientFriction = 0.5\n[enable_heat_transfer]\n[enable_surface_heating]\n"
    );
    for k in 0..10 {
        t.push_str(&format!(
            "[[particle]]\nposition = [{}, 0.0, {}]\nradius = 0.003\nmaterial = \"glass\"\n",
            -0.4 + 0.08 * k as f64,
            0.01 * k as f64
        ));
    }
    t.push_str(
        "[output]\nstatus_every = 0.002\nstatus = [\"time\", \"kinetic_energy\", \"heat_to_particles\", \
         \"heat_to_walls\", \"mean_temperature\", \"max_temperature\", \"removed_mass\"]\n",
    );
    t
}

/// Pixel row of value `v` and column of time `t` in a panel.
fn px(p: &PanelInfo, t: f64, v: f64) -> (i32, i32) {
    let a = &p.plot_area;
    let fx = (t - p.x_range.0) / (p.x_range.1 - p.x_range.0);
    let fy = (p.y_range.1 - v) / (p.y_range.1 - p.y_range.0);
    (
        a.left + (fx * (a.right - a.left - 1) as f64).round() as i32,
        a.top + (fy * (a.bottom - a.top - 1) as f64).round() as i32,
    )
}

fn is(c: &image::Rgb<u8>, want: [u8; 3]) -> bool {
    c.0.iter()
        .zip(want)
        .all(|(&a, b)| (a as i32 - b as i32).abs() <= 40)
}

/// Rows of the pixels of colour `want` in column `x` of a panel's plotting area.
fn line_rows(img: &image::RgbImage, p: &PanelInfo, x: i32, want: [u8; 3]) -> Vec<i32> {
    (p.plot_area.top..p.plot_area.bottom)
        .filter(|&y| is(img.get_pixel(x as u32, y as u32), want))
        .collect()
}

fn near(rows: &[i32], y: i32, tol: i32) -> bool {
    rows.iter().any(|&r| (r - y).abs() <= tol)
}

/// Panel `p` of `img` has its caption and axis labels: dark pixels above, left of and
/// below its plot area.
fn assert_labelled(img: &image::RgbImage, p: &PanelInfo) {
    let dark = |x0: i32, x1: i32, y0: i32, y1: i32| {
        (x0.max(0)..x1)
            .flat_map(|x| (y0.max(0)..y1).map(move |y| (x, y)))
            .filter(|&(x, y)| img.get_pixel(x as u32, y as u32).0.iter().all(|&c| c < 90))
            .count()
    };
    let a = &p.plot_area;
    assert!(
        dark(a.left, a.right, a.top - 40, a.top - 2) > 50,
        "{}: no caption",
        p.title
    );
    assert!(
        dark(a.left - 90, a.left - 2, a.top, a.bottom) > 50,
        "{}: no y labels",
        p.title
    );
    assert!(
        dark(a.left, a.right, a.bottom + 2, a.bottom + 44) > 50,
        "{}: no x labels",
        p.title
    );
}

#[test]
fn plot_panels_show_free_fall_and_the_removed_mass() {
    let dir = crate::common::scratch("plot");
    let _ = std::fs::remove_dir_all(dir.join("out"));
    crate::common::run_text(&dir, &falling_spheres(), false, false);
    let series = thermogran::output::read_status(&dir.join("out/result.h5")).unwrap();
    let png = dir.join("plot.png");
    let info = render_plot(&series, &[], "falling spheres", (1200, 900), &png).unwrap();
    assert!(info.missing.is_empty(), "{:?}", info.missing);
    let titles: Vec<&str> = info.panels.iter().map(|p| p.title.as_str()).collect();
    assert_eq!(
        titles,
        [
            "particle temperature (K)",
            "heat received (J)",
            "removed mass (kg)",
            "kinetic energy (J)"
        ]
    );
    let img = image::open(&png).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (1200, 900));
    let (blue, orange) = (LINE_COLOURS[0], LINE_COLOURS[1]);

    // kinetic energy: while all ten fall freely, KE = 10 · ½ m (g t)²
    let m = DENSITY * 4.0 / 3.0 * std::f64::consts::PI * 0.003f64.powi(3);
    let ke = &info.panels[3];
    for t in [0.04, 0.08, 0.12] {
        let (x, y) = px(ke, t, 10.0 * 0.5 * m * (G * t).powi(2));
        let rows = line_rows(&img, ke, x, blue);
        assert!(
            near(&rows, y, 3),
            "KE at t = {t}: line at rows {rows:?}, free fall at {y}"
        );
    }
    // removed mass: 0 until the first sphere reaches the floor, all ten after the last
    let rm = &info.panels[2];
    for (t, v) in [(0.05, 0.0), (0.12, 0.0), (0.22, 10.0 * m), (0.29, 10.0 * m)] {
        let (x, y) = px(rm, t, v);
        let rows = line_rows(&img, rm, x, blue);
        assert!(
            near(&rows, y, 3),
            "removed mass at t = {t}: line at rows {rows:?}, expected {y}"
        );
    }
    // temperatures: nothing heats, mean and max both at 293.15 K (the default): the
    // lines lie on one row, the legend shows both colours
    let temp = &info.panels[0];
    let (x, y) = px(temp, 0.15, 293.15);
    assert!(near(&line_rows(&img, temp, x, orange), y, 3));
    let count = |c: [u8; 3]| {
        (temp.plot_area.left..temp.plot_area.right)
            .flat_map(|x| line_rows(&img, temp, x, c))
            .count()
    };
    assert!(
        count(blue) > 10 && count(orange) > 100,
        "{} {}",
        count(blue),
        count(orange)
    );
    // every panel has its caption and axis labels
    for p in &info.panels {
        assert_labelled(&img, p);
    }
    // explicit quantities: one panel each; an unknown one is an error naming what there is
    let one = render_plot(&series, &["kinetic_energy".into()], "ke", (800, 600), &png).unwrap();
    assert_eq!(one.panels.len(), 1);
    let e = render_plot(&series, &["pressure".into()], "x", (800, 600), &png).unwrap_err();
    assert!(
        e.to_string().contains("no `pressure`") && e.to_string().contains("kinetic_energy"),
        "{e}"
    );
}
