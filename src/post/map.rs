//! Per-triangle wall maps: a mesh's temperature or heat flux rendered to a PNG.
//!
//! [`render_map`] draws every triangle filled with the colour of its value (the
//! viridis colour map, see [`colormap`]), a colour bar at the right with tick labels and
//! the quantity with its units, labelled axes and the title
//! `"<mesh_id>: <quantity> at t = <time> s"`. The image is exactly `width`×`height`.
//! Text is drawn with the DejaVu Sans font shipped in `assets/` (compiled in and
//! registered with plotters at run time), so no system font library is needed.
//!
//! # Views
//!
//! * [`View::Unrolled`] — for drums and cones. A point `p` is shown at
//!   (θ, s): `s = (p − origin)·axis` (axial position, m, on y) and θ (degrees,
//!   −180..180, on x) the angle of the radial part of `p − origin`, measured from `e1`
//!   towards `e2 = axis × e1`, where `e1` is the coordinate axis that follows the
//!   axis' dominant component cyclically (x → y, y → z, z → x), made perpendicular to
//!   the axis. For a drum about +y that is θ = atan2(x, z); about +z, θ = atan2(y, x).
//!   Triangles that straddle the θ = ±180° seam are unwrapped around their own centroid
//!   and drawn twice, shifted by ±360° and clipped to the map, so no band crosses it.
//!   **End caps are omitted**: triangles whose unit normal has |n·axis| ≥ 0.9 (the flat
//!   ends of a drum) are not drawn; a note at the bottom of the image says how many were
//!   left out and [`MapInfo::hidden_triangles`] counts them. A vertex on the axis (a cone's
//!   tip) takes its triangle's centroid angle.
//! * [`View::Orthographic`] — projection on the plane perpendicular to `normal`, with
//!   equal scales on both axes. For a normal along a coordinate axis the axes are the two
//!   other coordinates in order (normal x: y, z; normal y: x, z; normal z: x, y),
//!   labelled `"x [m]"` etc.; otherwise `u` is world x (or y when the normal is close to
//!   x) made perpendicular to the normal, `v = ±normal × u` with the sign that keeps the
//!   picture upright (v's z component ≥ 0, or its y component for a normal closest to z),
//!   and the labels give `u`, `v`.
//!   Overlapping triangles are painted far to near.
//! * [`View::Unfolded`] — a box opened out flat: floor in the middle seen from above,
//!   the four side walls folded out around it at their height above the floor, a top
//!   beyond the y = max wall (see the variant's doc). Every face of a box is seen face-on.
//! * [`View::Auto`] — detects a surface of revolution. Candidate axes are x, y, z and
//!   the principal axes of the surface's second moment (nalgebra's `SymmetricEigen`).
//!   For each candidate, the "mantle" triangles (|n·axis| < 0.9) must be at least 30 %
//!   of the area; a least-squares fit `|q − c|² = k0 + k1 s + k2 s²` of their vertices
//!   (q the position across the axis, c the axis' position) gives the axis line and a
//!   radius profile r(s) (cylinders, cones, spheres are exact); it is accepted when the
//!   rms radial residual is below 3 % of the mean radius, the facet normals are nearly
//!   free of a tangential component (area-weighted mean |n·t̂| < 0.2) and the mantle
//!   covers at least 90° of θ. The best accepted candidate gives an `Unrolled` view
//!   (origin: the point of the axis nearest the world origin, so for a drum about y the
//!   axial position is y); if none is accepted, `Orthographic` along the principal
//!   direction of smallest extent.
//!
//! # Pixels
//!
//! [`MapInfo`] returns the resolved view, the data ranges and the plotting rectangle, and
//! [`MapInfo::project`] / [`MapInfo::data_to_pixel`] map a 3-D point to the pixel where
//! it is drawn (the same arithmetic as plotters' f64 axes).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use nalgebra::{DMatrix, DVector, Matrix3, SymmetricEigen, Vector3};
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::prelude::*;
use plotters::style::{FontFamily, FontStyle};

use super::DrawError;

/// The font shipped with the crate (DejaVu Sans, licence in `assets/FONT-LICENSE`).
static FONT_TTF: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Which picture of the mesh to draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum View {
    /// Unrolled for a surface of revolution, orthographic otherwise (see the module doc).
    Auto,
    /// (angle about `axis` in degrees, axial position in m) through `origin`.
    Unrolled { axis: [f64; 3], origin: [f64; 3] },
    /// Projection on the plane perpendicular to `normal`.
    Orthographic { normal: [f64; 3] },
    /// A box opened out flat (for boxes and bins): the faces of the mesh's bounding box
    /// as a cross-shaped net seen from above, the floor (z = min) in the middle at its
    /// (x, y), the four side walls folded out around it, each at its distance above the
    /// floor beyond the floor's edge (the wall at x = max to the right, x = min to the
    /// left, y = max up, y = min down), a top (z = max) beyond the y = max wall. A
    /// triangle belongs to the face its normal's largest component points across, on the
    /// side of the box centre its centroid lies.
    Unfolded,
}

/// What to draw and where.
#[derive(Debug, Clone)]
pub struct MapRequest<'a> {
    pub vertices: &'a [[f64; 3]],
    pub triangles: &'a [[u32; 3]],
    /// One value per triangle.
    pub values: &'a [f64],
    /// "temperature" (K) | "heat_flux" (W/m²) | other: shown as is.
    pub quantity: &'a str,
    /// Units for the colour bar; empty: K for temperature, W/m² for heat_flux.
    pub units: &'a str,
    pub mesh_id: &'a str,
    /// Simulation time of the data, s.
    pub time: f64,
    pub view: View,
    pub width: u32,
    pub height: u32,
    /// Colour-bar limits; default min..max of the values.
    pub range: Option<(f64, f64)>,
}

/// A pixel rectangle, `left..right` × `top..bottom` (right and bottom exclusive).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PixelRect {
    pub left: i32,
    pub top: i32,
    pub right: i32,
    pub bottom: i32,
}

/// What [`render_map`] drew.
#[derive(Debug, Clone)]
pub struct MapInfo {
    /// Smallest and largest value of the data.
    pub min: f64,
    pub max: f64,
    /// Limits of the colour bar (the request's range, or min..max widened slightly when
    /// all values are equal). `bar_range.0` has `colormap(0.0)`, `bar_range.1` `colormap(1.0)`.
    pub bar_range: (f64, f64),
    /// "unrolled about axis (..) through (..)" or "orthographic along (..)".
    pub view_used: String,
    /// The view actually used (never `Auto`).
    pub view: View,
    /// The colour map: t in 0..1 → sRGB.
    pub colormap: fn(f64) -> [u8; 3],
    /// Data ranges of the map's axes (x: θ in degrees or u in m; y: axial position or v).
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
    /// The map's plotting rectangle.
    pub plot_area: PixelRect,
    /// The colour bar's rectangle: top row `colormap(1.0)`, bottom row `colormap(0.0)`.
    pub bar_area: PixelRect,
    /// Triangles not drawn (end caps in the unrolled view).
    pub hidden_triangles: usize,
    /// Triangles seen (nearly) edge-on in an orthographic view (|n·view| below
    /// [`EDGE_ON_COS`]): drawn, but as slivers, so their values cannot be seen.
    pub edge_on_triangles: usize,
    // plotters' pixel limits of the axes: x (left, right), y (bottom, top)
    px_x: (i32, i32),
    px_y: (i32, i32),
    proj: Projection,
}

impl MapInfo {
    /// Map coordinates (x, y) of a 3-D point in the view used (θ is in −180..180).
    pub fn project(&self, p: [f64; 3]) -> [f64; 2] {
        self.proj.map(Vector3::from(p))
    }

    /// The pixel where map coordinates (x, y) are drawn.
    pub fn data_to_pixel(&self, x: f64, y: f64) -> (i32, i32) {
        (
            axis_map(x, self.x_range, self.px_x),
            axis_map(y, self.y_range, self.px_y),
        )
    }

    /// Position of a value on the colour bar, 0 (bottom) ..= 1 (top), clamped.
    pub fn value_to_t(&self, v: f64) -> f64 {
        let (lo, hi) = self.bar_range;
        ((v - lo) / (hi - lo)).clamp(0.0, 1.0)
    }
}

/// Why a map could not be drawn. Every message names the output file.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    #[error("map {}: the mesh has no triangles", .path.display())]
    EmptyMesh { path: PathBuf },
    #[error("map {}: {values} values for {triangles} triangles", .path.display())]
    LengthMismatch {
        path: PathBuf,
        values: usize,
        triangles: usize,
    },
    #[error("map {}: the value of triangle {index} is not finite ({value})", .path.display())]
    NonFiniteValue {
        path: PathBuf,
        index: usize,
        value: f64,
    },
    #[error("map {}: vertex {index} has a non-finite coordinate", .path.display())]
    NonFiniteVertex { path: PathBuf, index: usize },
    #[error("map {}: triangle {triangle} refers to vertex {vertex}, but there are {count} vertices", .path.display())]
    BadIndex {
        path: PathBuf,
        triangle: usize,
        vertex: u32,
        count: usize,
    },
    #[error("map {}: invalid colour range {lo}..{hi} (needs finite lo < hi)", .path.display())]
    BadRange { path: PathBuf, lo: f64, hi: f64 },
    #[error("map {}: invalid view: {reason}", .path.display())]
    BadView { path: PathBuf, reason: String },
    #[error("map {}: image size {width}x{height} is out of range (at least {MIN_W}x{MIN_H}, at most {MAX_SIDE}x{MAX_SIDE})", .path.display())]
    BadSize {
        path: PathBuf,
        width: u32,
        height: u32,
    },
    #[error("map {}: the output file name must end in .png", .path.display())]
    NotPng { path: PathBuf },
    #[error("map {}: nothing to draw: {reason}", .path.display())]
    NothingToDraw { path: PathBuf, reason: String },
    #[error("map {}: cannot draw or write the image", .path.display())]
    Render {
        path: PathBuf,
        #[source]
        cause: DrawError,
    },
}

const MIN_W: u32 = 200;
const MIN_H: u32 = 150;
/// Largest side (pixels): 16384² RGB is 0.8 GB in memory; the drawing backend's byte
/// offsets overflow not far above (100000² panicked inside it).
const MAX_SIDE: u32 = 16384;
/// |n·axis| at and above which a triangle is an end cap (not part of the mantle).
const CAP_COS: f64 = 0.9;
/// |n·view direction| below which a triangle is seen edge-on in an orthographic view
/// (within about 6° of parallel to the line of sight).
pub const EDGE_ON_COS: f64 = 0.1;

/// Viridis, t in 0..1 (clamped; NaN → 0) → sRGB, linear interpolation between control
/// points.
///
/// Control points: the 10 evenly spaced samples of matplotlib's viridis colour map
/// (Stéfan van der Walt and Nathaniel Smith, 2015, <https://bids.github.io/colormap/>),
/// as published by the R package viridisLite, `viridis(10)`, written as its `#RRGGBB` codes.
pub fn colormap(t: f64) -> [u8; 3] {
    const CP: [u32; 10] = [
        0x440154, 0x482878, 0x3E4A89, 0x31688E, 0x26828E, 0x1F9E89, 0x35B779, 0x6DCD59, 0xB4DE2C,
        0xFDE725,
    ];
    let rgb = |c: u32| [(c >> 16) as u8, (c >> 8) as u8, c as u8];
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (CP.len() - 1) as f64;
    let i = (x.floor() as usize).min(CP.len() - 2);
    let f = x - i as f64;
    let mut out = [0u8; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let a = rgb(CP[i])[k] as f64;
        let b = rgb(CP[i + 1])[k] as f64;
        *o = (a + (b - a) * f).round() as u8;
    }
    out
}

/// Render `req` to the PNG file `out`.
pub fn render_map(req: &MapRequest, out: &Path) -> Result<MapInfo, MapError> {
    let path = || out.to_path_buf();
    validate(req, out)?;
    let (min, max, bar_range) = colour_range(req, out)?;
    let geom = Geometry::new(req.vertices, req.triangles);
    let proj = projection(req, &geom, out)?;
    let (polys, hidden, edge_on) = polygons(req, &geom, &proj);
    if polys.is_empty() {
        return Err(MapError::NothingToDraw {
            path: path(),
            reason: format!(
                "all {} triangles are end caps (normals along the unrolling axis)",
                req.triangles.len()
            ),
        });
    }
    let (xr, yr) = map_ranges(&polys, matches!(proj, Projection::Unrolled { .. }));
    let ctx = DrawCtx {
        req,
        proj: &proj,
        polys: &polys,
        bar_range,
        xr,
        yr,
        hidden,
        edge_on,
    };
    let drawn = ctx.draw(out).map_err(|cause| MapError::Render {
        path: path(),
        cause,
    })?;

    Ok(MapInfo {
        min,
        max,
        bar_range,
        view_used: proj.describe(),
        view: proj.view(),
        colormap,
        x_range: drawn.xr,
        y_range: drawn.yr,
        plot_area: drawn.plot_area,
        bar_area: drawn.bar_area,
        hidden_triangles: hidden,
        edge_on_triangles: edge_on,
        px_x: drawn.px_x,
        px_y: drawn.px_y,
        proj,
    })
}

/// A triangle's index and its outline in map coordinates.
type MapPolygon = (usize, Vec<(f64, f64)>);

/// The values' range and the colour bar's: the given `range` (finite, lo ≤ hi) or the
/// values', widened where it is empty.
fn colour_range(req: &MapRequest, out: &Path) -> Result<(f64, f64, (f64, f64)), MapError> {
    let path = || out.to_path_buf();
    let (min, max) = req
        .values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let bar_range = match req.range {
        Some((lo, hi)) => {
            if !(lo.is_finite() && hi.is_finite()) || lo > hi {
                return Err(MapError::BadRange {
                    path: path(),
                    lo,
                    hi,
                });
            }
            widen(lo, hi)
        }
        None => widen(min, max),
    };

    Ok((min, max, bar_range))
}

/// The projection of `req.view` (`auto`: detected from the geometry), its axis or normal
/// checked.
fn projection(req: &MapRequest, geom: &Geometry, out: &Path) -> Result<Projection, MapError> {
    let path = || out.to_path_buf();
    Ok(match req.view {
        View::Auto => detect(geom),
        View::Unrolled { axis, origin } => {
            let a = unit(axis).ok_or_else(|| MapError::BadView {
                path: path(),
                reason: format!("unrolled axis {axis:?} is not a finite non-zero vector"),
            })?;
            if !origin.iter().all(|c| c.is_finite()) {
                return Err(MapError::BadView {
                    path: path(),
                    reason: format!("unrolled origin {origin:?} is not finite"),
                });
            }
            Projection::unrolled(a, Vector3::from(origin))
        }
        View::Orthographic { normal } => {
            let n = unit(normal).ok_or_else(|| MapError::BadView {
                path: path(),
                reason: format!("orthographic normal {normal:?} is not a finite non-zero vector"),
            })?;
            Projection::orthographic(n)
        }
        View::Unfolded => {
            let (mut lo, mut hi) = (
                Vector3::repeat(f64::INFINITY),
                Vector3::repeat(f64::NEG_INFINITY),
            );
            for v in req.vertices {
                let v = Vector3::from(*v);
                lo = lo.inf(&v);
                hi = hi.sup(&v);
            }
            Projection::Unfolded { lo, hi }
        }
    })
}

/// The triangles as polygons in map coordinates, with the triangle index, in drawing
/// order (unrolled: end caps left out and triangles across the seam drawn on both sides;
/// projections: far to near); with the counts of hidden end caps and edge-on triangles.
/// Polygons clipped to fewer than three points are dropped.
fn polygons(
    req: &MapRequest,
    geom: &Geometry,
    proj: &Projection,
) -> (Vec<MapPolygon>, usize, usize) {
    let mut polys: Vec<MapPolygon> = Vec::with_capacity(req.triangles.len());
    let mut hidden = 0usize;
    let mut edge_on = 0usize;
    match proj {
        Projection::Unrolled { a, .. } => {
            for t in 0..req.triangles.len() {
                if geom.normals[t].dot(a).abs() >= CAP_COS {
                    hidden += 1;
                    continue;
                }
                let pts = unrolled_triangle(proj, geom, t);
                let lo = pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
                let hi = pts.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
                if hi > 180.0 {
                    polys.push((t, clip_x(&shift(&pts, -360.0), -180.0, 180.0)));
                }
                if lo < -180.0 {
                    polys.push((t, clip_x(&shift(&pts, 360.0), -180.0, 180.0)));
                }
                polys.push((t, clip_x(&pts, -180.0, 180.0)));
            }
        }
        Projection::Ortho { toward, n, .. } => {
            edge_on = geom
                .normals
                .iter()
                .filter(|m| m.dot(n).abs() < EDGE_ON_COS)
                .count();
            let mut order: Vec<usize> = (0..req.triangles.len()).collect();
            let depth: Vec<f64> = geom.centroids.iter().map(|c| c.dot(toward)).collect();
            order.sort_by(|&i, &j| depth[i].total_cmp(&depth[j]));
            for t in order {
                let tri = req.triangles[t];
                let pts = tri
                    .iter()
                    .map(|&i| {
                        let m = proj.map(Vector3::from(req.vertices[i as usize]));
                        (m[0], m[1])
                    })
                    .collect();
                polys.push((t, pts));
            }
        }
        Projection::Unfolded { .. } => {
            for t in 0..req.triangles.len() {
                let face = proj.face_of(geom, t);
                let pts = geom.verts[t]
                    .iter()
                    .map(|&v| {
                        let m = proj.unfold(v, face);
                        (m[0], m[1])
                    })
                    .collect();
                polys.push((t, pts));
            }
        }
    }
    polys.retain(|(_, p)| p.len() >= 3);
    (polys, hidden, edge_on)
}

/// The map's x and y ranges: unrolled, the full turn −180..180° and the axial extent;
/// otherwise the polygons' extent padded by 3 %.
fn map_ranges(polys: &[MapPolygon], unrolled: bool) -> ((f64, f64), (f64, f64)) {
    let (mut ylo, mut yhi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut xlo, mut xhi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (_, p) in polys {
        for &(x, y) in p {
            xlo = xlo.min(x);
            xhi = xhi.max(x);
            ylo = ylo.min(y);
            yhi = yhi.max(y);
        }
    }
    if unrolled {
        ((-180.0, 180.0), pad_range(ylo, yhi, 0.0))
    } else {
        (pad_range(xlo, xhi, 0.03), pad_range(ylo, yhi, 0.03))
    }
}

fn validate(req: &MapRequest, out: &Path) -> Result<(), MapError> {
    let path = || out.to_path_buf();
    let is_png = out
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if !is_png {
        return Err(MapError::NotPng { path: path() });
    }
    if req.width < MIN_W || req.height < MIN_H || req.width.max(req.height) > MAX_SIDE {
        return Err(MapError::BadSize {
            path: path(),
            width: req.width,
            height: req.height,
        });
    }
    if req.triangles.is_empty() {
        return Err(MapError::EmptyMesh { path: path() });
    }
    if req.values.len() != req.triangles.len() {
        return Err(MapError::LengthMismatch {
            path: path(),
            values: req.values.len(),
            triangles: req.triangles.len(),
        });
    }
    if let Some((index, &value)) = req.values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(MapError::NonFiniteValue {
            path: path(),
            index,
            value,
        });
    }
    for (triangle, tri) in req.triangles.iter().enumerate() {
        for &vertex in tri {
            if vertex as usize >= req.vertices.len() {
                return Err(MapError::BadIndex {
                    path: path(),
                    triangle,
                    vertex,
                    count: req.vertices.len(),
                });
            }
            if !req.vertices[vertex as usize].iter().all(|c| c.is_finite()) {
                return Err(MapError::NonFiniteVertex {
                    path: path(),
                    index: vertex as usize,
                });
            }
        }
    }
    Ok(())
}

/// Colour-bar limits: equal limits get a tiny range around the value.
fn widen(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo {
        (lo, hi)
    } else {
        let d = (lo.abs() * 1e-6).max(1e-9);
        (lo - d, hi + d)
    }
}

/// A data range with `frac` padding on both ends; degenerate ranges get a small width.
fn pad_range(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
    if hi > lo {
        let d = (hi - lo) * frac;
        (lo - d, hi + d)
    } else {
        let d = (lo.abs() * 0.05).max(1e-3);
        (lo - d, hi + d)
    }
}

fn unit(v: [f64; 3]) -> Option<Vector3<f64>> {
    let v = Vector3::from(v);
    let n = v.norm();
    (n.is_finite() && n > 0.0).then(|| v / n)
}

/// plotters' mapping of an f64 axis value to a pixel (`RangedCoordf64::map`).
fn axis_map(v: f64, (lo, hi): (f64, f64), (p0, p1): (i32, i32)) -> i32 {
    let len = p1 - p0;
    let f = (v - lo) / (hi - lo);
    if len > 0 {
        p0 + (len as f64 * f + 1e-3).floor() as i32
    } else {
        p0 + (len as f64 * f - 1e-3).ceil() as i32
    }
}

// ---------------------------------------------------------------------------------------
// Geometry and views

struct Geometry {
    centroids: Vec<Vector3<f64>>,
    /// Unit normals (zero for degenerate triangles).
    normals: Vec<Vector3<f64>>,
    areas: Vec<f64>,
    verts: Vec<[Vector3<f64>; 3]>,
}

impl Geometry {
    fn new(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> Self {
        let n = triangles.len();
        let mut g = Geometry {
            centroids: Vec::with_capacity(n),
            normals: Vec::with_capacity(n),
            areas: Vec::with_capacity(n),
            verts: Vec::with_capacity(n),
        };
        for tri in triangles {
            let p = tri.map(|i| Vector3::from(vertices[i as usize]));
            let c = (p[0] + p[1] + p[2]) / 3.0;
            let cr = (p[1] - p[0]).cross(&(p[2] - p[0]));
            let len = cr.norm();
            g.centroids.push(c);
            g.normals.push(if len > 0.0 {
                cr / len
            } else {
                Vector3::zeros()
            });
            g.areas.push(0.5 * len);
            g.verts.push(p);
        }
        g
    }
}

#[derive(Debug, Clone)]
enum Projection {
    Unrolled {
        a: Vector3<f64>,
        e1: Vector3<f64>,
        e2: Vector3<f64>,
        origin: Vector3<f64>,
    },
    Ortho {
        n: Vector3<f64>,
        u: Vector3<f64>,
        v: Vector3<f64>,
        /// Toward the viewer (u × v).
        toward: Vector3<f64>,
        labels: (String, String),
    },
    /// The box net of [`View::Unfolded`] over the bounding box `lo`..`hi`.
    Unfolded { lo: Vector3<f64>, hi: Vector3<f64> },
}

/// A face of the box net: the axis across it and whether it is the high side.
#[derive(Debug, Clone, Copy)]
struct BoxFace {
    axis: usize,
    high: bool,
}

const AXES: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
const AXIS_NAMES: [&str; 3] = ["x", "y", "z"];

fn dominant(v: &Vector3<f64>) -> usize {
    let a = v.abs();
    if a.x >= a.y && a.x >= a.z {
        0
    } else if a.y >= a.z {
        1
    } else {
        2
    }
}

impl Projection {
    fn unrolled(a: Vector3<f64>, origin: Vector3<f64>) -> Self {
        let r = Vector3::from(AXES[(dominant(&a) + 1) % 3]);
        let e1 = (r - a * r.dot(&a)).normalize();
        let e2 = a.cross(&e1);
        Projection::Unrolled { a, e1, e2, origin }
    }

    fn orthographic(n: Vector3<f64>) -> Self {
        let d = dominant(&n);
        let (u, v, labels) = if n[d].abs() > 1.0 - 1e-12 {
            let (i, j) = match d {
                0 => (1, 2),
                1 => (0, 2),
                _ => (0, 1),
            };
            (
                Vector3::from(AXES[i]),
                Vector3::from(AXES[j]),
                (
                    format!("{} [m]", AXIS_NAMES[i]),
                    format!("{} [m]", AXIS_NAMES[j]),
                ),
            )
        } else {
            let r = Vector3::from(AXES[if d == 0 { 1 } else { 0 }]);
            let u = (r - n * r.dot(&n)).normalize();
            // upright: v has the sign of the axis that points up in the nearest coordinate
            // view (z, or y seen from above); its other sign would show the mesh upside
            // down (the picture is then the one seen from the other side)
            let up = if d == 2 { 1 } else { 2 };
            let v = n.cross(&u);
            let v = if v[up] < 0.0 { -v } else { v };
            (
                u,
                v,
                (
                    format!("u [m], u = {}", fmt_vec(&u)),
                    format!("v [m], v = {}", fmt_vec(&v)),
                ),
            )
        };
        Projection::Ortho {
            n,
            u,
            v,
            toward: u.cross(&v),
            labels,
        }
    }

    fn map(&self, p: Vector3<f64>) -> [f64; 2] {
        match self {
            Projection::Unrolled { a, e1, e2, origin } => {
                let r = p - origin;
                [r.dot(e2).atan2(r.dot(e1)).to_degrees(), r.dot(a)]
            }
            Projection::Ortho { u, v, .. } => [p.dot(u), p.dot(v)],
            Projection::Unfolded { lo, hi } => {
                // a lone point belongs to the nearest face of the box
                let (mut best, mut face) = (
                    f64::INFINITY,
                    BoxFace {
                        axis: 2,
                        high: false,
                    },
                );
                for axis in [2, 0, 1] {
                    for (high, d) in [(false, p[axis] - lo[axis]), (true, hi[axis] - p[axis])] {
                        if d.abs() < best {
                            (best, face) = (d.abs(), BoxFace { axis, high });
                        }
                    }
                }
                self.unfold(p, face)
            }
        }
    }

    /// A point of face `face` of the box net (see [`View::Unfolded`]).
    fn unfold(&self, p: Vector3<f64>, face: BoxFace) -> [f64; 2] {
        let Projection::Unfolded { lo, hi } = self else {
            unreachable!("unfold needs the box net")
        };
        let up = p.z - lo.z;
        match (face.axis, face.high) {
            (0, false) => [lo.x - up, p.y],
            (0, true) => [hi.x + up, p.y],
            (1, false) => [p.x, lo.y - up],
            (1, true) => [p.x, hi.y + up],
            (_, false) => [p.x, p.y],
            (_, true) => [p.x, hi.y + (hi.z - lo.z) + (hi.y - p.y)],
        }
    }

    /// The face of the box net triangle `t` is drawn on.
    fn face_of(&self, geom: &Geometry, t: usize) -> BoxFace {
        let Projection::Unfolded { lo, hi } = self else {
            unreachable!("face_of needs the box net")
        };
        let n = geom.normals[t];
        // a degenerate triangle (zero normal) counts as floor or top
        let axis = if n == Vector3::zeros() {
            2
        } else {
            dominant(&n)
        };
        BoxFace {
            axis,
            high: geom.centroids[t][axis] > 0.5 * (lo[axis] + hi[axis]),
        }
    }

    fn view(&self) -> View {
        match self {
            Projection::Unrolled { a, origin, .. } => View::Unrolled {
                axis: (*a).into(),
                origin: (*origin).into(),
            },
            Projection::Ortho { n, .. } => View::Orthographic {
                normal: (*n).into(),
            },
            Projection::Unfolded { .. } => View::Unfolded,
        }
    }

    fn describe(&self) -> String {
        match self {
            Projection::Unrolled { a, origin, .. } => format!(
                "unrolled about axis {} through {}",
                fmt_vec(a),
                fmt_vec(origin)
            ),
            Projection::Ortho { n, .. } => format!("orthographic along {}", fmt_vec(n)),
            Projection::Unfolded { lo, hi } => format!(
                "unfolded box {} .. {} (floor in the middle, side walls folded out)",
                fmt_vec(lo),
                fmt_vec(hi)
            ),
        }
    }

    fn labels(&self) -> (String, String) {
        match self {
            Projection::Unrolled { a, e1, e2, .. } => (
                format!(
                    "angle about {} [deg]: 0 along {}, +90 along {}",
                    fmt_vec(a),
                    fmt_vec(e1),
                    fmt_vec(e2)
                ),
                format!("axial position along {} [m]", fmt_vec(a)),
            ),
            Projection::Ortho { labels, .. } => labels.clone(),
            Projection::Unfolded { .. } => (
                "x [m] (the walls at min and max x folded out left and right)".to_string(),
                "y [m] (the walls at min and max y folded out down and up, the top beyond)"
                    .to_string(),
            ),
        }
    }
}

fn fmt_vec(v: &Vector3<f64>) -> String {
    let c = |x: f64| {
        let x = if x.abs() < 5e-13 { 0.0 } else { x };
        let s = format!("{x:.3}");
        let s = s.trim_end_matches('0').trim_end_matches('.').to_string();
        if s == "-0" {
            "0".to_string()
        } else {
            s
        }
    };
    format!("({}, {}, {})", c(v.x), c(v.y), c(v.z))
}

/// Triangle `t` in (θ, s), θ unwrapped around the centroid's angle (so it may leave
/// −180..180 by less than half a turn). A vertex on the axis takes the centroid's angle.
fn unrolled_triangle(proj: &Projection, geom: &Geometry, t: usize) -> Vec<(f64, f64)> {
    let Projection::Unrolled { a, e1, e2, origin } = proj else {
        unreachable!("unrolled_triangle needs an unrolled projection")
    };
    let angle = |r: Vector3<f64>| r.dot(e2).atan2(r.dot(e1)).to_degrees();
    let c = geom.centroids[t] - origin;
    let tc = angle(c);
    let tiny = 1e-12 * (1.0 + c.norm());
    geom.verts[t]
        .iter()
        .map(|v| {
            let r = v - origin;
            let s = r.dot(a);
            let radial = r - a * s;
            let th = if radial.norm() <= tiny {
                tc
            } else {
                tc + (angle(r) - tc + 180.0).rem_euclid(360.0) - 180.0
            };
            (th, s)
        })
        .collect()
}

fn shift(p: &[(f64, f64)], dx: f64) -> Vec<(f64, f64)> {
    p.iter().map(|&(x, y)| (x + dx, y)).collect()
}

/// Sutherland–Hodgman clipping of a polygon to `lo <= x <= hi`.
fn clip_x(p: &[(f64, f64)], lo: f64, hi: f64) -> Vec<(f64, f64)> {
    fn half(p: &[(f64, f64)], inside: impl Fn(f64) -> bool, edge: f64) -> Vec<(f64, f64)> {
        let mut out = Vec::with_capacity(p.len() + 2);
        for i in 0..p.len() {
            let a = p[i];
            let b = p[(i + 1) % p.len()];
            let (ia, ib) = (inside(a.0), inside(b.0));
            if ia {
                out.push(a);
            }
            if ia != ib {
                let f = (edge - a.0) / (b.0 - a.0);
                out.push((edge, a.1 + f * (b.1 - a.1)));
            }
        }
        out
    }
    if p.iter().all(|q| q.0 >= lo && q.0 <= hi) {
        return p.to_vec();
    }
    let p = half(p, |x| x >= lo, lo);
    if p.is_empty() {
        return p;
    }
    half(&p, |x| x <= hi, hi)
}

/// View::Auto: a surface of revolution → Unrolled, otherwise Orthographic along the
/// direction of smallest extent (see the module doc).
fn detect(g: &Geometry) -> Projection {
    let total: f64 = g.areas.iter().sum();
    if total.is_nan() || total <= 0.0 {
        return Projection::orthographic(Vector3::z());
    }
    let mut m = Vector3::zeros();
    for (c, &a) in g.centroids.iter().zip(&g.areas) {
        m += c * a;
    }
    m /= total;
    // Second moment of the surface about m: ∫ d dᵀ dA = A/12 (Σ dᵢdᵢᵀ + s sᵀ), s = Σ dᵢ.
    let mut cov = Matrix3::zeros();
    for (v, &a) in g.verts.iter().zip(&g.areas) {
        let d = v.map(|p| p - m);
        let s = d[0] + d[1] + d[2];
        let mut acc = s * s.transpose();
        for di in &d {
            acc += di * di.transpose();
        }
        cov += acc * (a / 12.0);
    }
    cov /= total;
    let scale = cov.trace().sqrt().max(f64::MIN_POSITIVE);
    let eig = SymmetricEigen::new(cov);

    let snap = |v: Vector3<f64>| -> Vector3<f64> {
        let d = dominant(&v);
        let v = if v[d] < 0.0 { -v } else { v };
        if v[d] > 1.0f64.to_radians().cos() {
            Vector3::from(AXES[d])
        } else {
            v
        }
    };
    let mut cands: Vec<Vector3<f64>> = AXES.iter().map(|&a| Vector3::from(a)).collect();
    for i in 0..3 {
        let v = snap(eig.eigenvectors.column(i).into_owned());
        if cands.iter().all(|c| c.dot(&v).abs() < 1.0 - 1e-9) {
            cands.push(v);
        }
    }
    let mut best: Option<(f64, Projection)> = None;
    for a in cands {
        if let Some((score, origin)) = revolution_fit(g, a, m, scale, total) {
            // strict improvement needed: ties favour the coordinate axes (tried first)
            if best.as_ref().is_none_or(|(b, _)| score < b - 1e-6) {
                best = Some((score, Projection::unrolled(a, origin)));
            }
        }
    }
    if let Some((_, p)) = best {
        return p;
    }
    let imin = (0..3)
        .min_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]))
        .unwrap_or(2);
    Projection::orthographic(snap(eig.eigenvectors.column(imin).into_owned()))
}

/// Does the surface look like a surface of revolution about direction `a`? Returns a
/// score (lower is better) and the axis' point nearest the world origin.
fn revolution_fit(
    g: &Geometry,
    a: Vector3<f64>,
    m: Vector3<f64>,
    scale: f64,
    total: f64,
) -> Option<(f64, Vector3<f64>)> {
    let Projection::Unrolled { e1, e2, .. } = Projection::unrolled(a, Vector3::zeros()) else {
        unreachable!()
    };
    let mantle: Vec<usize> = (0..g.areas.len())
        .filter(|&t| g.areas[t] > 0.0 && g.normals[t].dot(&a).abs() < CAP_COS)
        .collect();
    let mantle_area: f64 = mantle.iter().map(|&t| g.areas[t]).sum();
    if mantle_area < 0.3 * total || mantle.len() < 2 {
        return None;
    }
    // local coordinates: q across the axis, s along it, scaled to O(1)
    let local = |p: &Vector3<f64>| {
        let d = (p - m) / scale;
        (d.dot(&e1), d.dot(&e2), d.dot(&a))
    };
    let rows = mantle.len() * 3;
    let mut mat = DMatrix::<f64>::zeros(rows, 5);
    let mut rhs = DVector::<f64>::zeros(rows);
    let mut pts = Vec::with_capacity(rows);
    for (k, &t) in mantle.iter().enumerate() {
        for (j, v) in g.verts[t].iter().enumerate() {
            let (q1, q2, s) = local(v);
            let r = 3 * k + j;
            mat.row_mut(r)
                .copy_from_slice(&[2.0 * q1, 2.0 * q2, 1.0, s, s * s]);
            rhs[r] = q1 * q1 + q2 * q2;
            pts.push((q1, q2, s));
        }
    }
    let x = mat.svd(true, true).solve(&rhs, 1e-12).ok()?;
    let (c1, c2) = (x[0], x[1]);
    let (mut sum_d, mut sum_r2) = (0.0, 0.0);
    for &(q1, q2, s) in &pts {
        let d = (q1 - c1).hypot(q2 - c2);
        let r = (c1 * c1 + c2 * c2 + x[2] + x[3] * s + x[4] * s * s)
            .max(0.0)
            .sqrt();
        sum_d += d;
        sum_r2 += (d - r) * (d - r);
    }
    let n = pts.len() as f64;
    let mean_r = sum_d / n;
    if mean_r.is_nan() || mean_r <= 1e-9 {
        return None;
    }
    let rms = (sum_r2 / n).sqrt() / mean_r;
    if rms.is_nan() || rms >= 0.03 {
        return None;
    }
    let mut tang = 0.0;
    let mut bins = [false; 36];
    for &t in &mantle {
        let (q1, q2, _) = local(&g.centroids[t]);
        let (r1, r2) = (q1 - c1, q2 - c2);
        let len = r1.hypot(r2);
        if len <= 0.0 {
            tang += g.areas[t];
            continue;
        }
        let radial = (e1 * r1 + e2 * r2) / len;
        tang += g.areas[t] * g.normals[t].dot(&a.cross(&radial)).abs();
        let th = r2.atan2(r1).to_degrees();
        bins[(((th + 180.0) / 10.0) as usize).min(35)] = true;
    }
    let tang = tang / mantle_area;
    if tang.is_nan() || tang >= 0.2 || bins.iter().filter(|&&b| b).count() < 9 {
        return None;
    }
    let o = m + (e1 * c1 + e2 * c2) * scale;
    Some((rms + tang, o - a * o.dot(&a)))
}

// ---------------------------------------------------------------------------------------
// Drawing

struct DrawCtx<'a> {
    req: &'a MapRequest<'a>,
    proj: &'a Projection,
    polys: &'a [(usize, Vec<(f64, f64)>)],
    bar_range: (f64, f64),
    xr: (f64, f64),
    yr: (f64, f64),
    hidden: usize,
    edge_on: usize,
}

struct Drawn {
    xr: (f64, f64),
    yr: (f64, f64),
    plot_area: PixelRect,
    bar_area: PixelRect,
    px_x: (i32, i32),
    px_y: (i32, i32),
}

/// Register the shipped font with plotters once (the maps and the study plot draw with it).
pub(crate) fn ensure_font() -> Result<(), DrawError> {
    static FONT: OnceLock<bool> = OnceLock::new();
    let loaded = FONT.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT_TTF).is_ok()
    });
    if *loaded {
        Ok(())
    } else {
        Err(DrawError::Font)
    }
}

/// An f64 axis with given tick positions (plotters' `WithKeyPoints` cannot take a label
/// formatter); it maps values exactly like plotters' f64 axes.
struct Ticked {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
}

impl Ticked {
    fn new((lo, hi): (f64, f64), ticks: Vec<f64>) -> Self {
        Ticked { lo, hi, ticks }
    }
}

impl Ranged for Ticked {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;
    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        axis_map(*v, (self.lo, self.hi), limit)
    }
    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.max_num_points() == 0 {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }
    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

fn rect_of(r: (std::ops::Range<i32>, std::ops::Range<i32>)) -> PixelRect {
    PixelRect {
        left: r.0.start,
        right: r.0.end,
        top: r.1.start,
        bottom: r.1.end,
    }
}

fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// The bitmap drawing area the map is drawn on.
type Area<'b> = DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>;

/// Pixel sizes and fonts, scaled with the image: 1 at 800×600, never below readable.
struct Sizing {
    k: f64,
    tick_font: FontDesc<'static>,
    desc_font: FontDesc<'static>,
}

impl Sizing {
    fn new(w: u32, h: u32) -> Sizing {
        let k = ((w as f64 * h as f64).sqrt() / 690.0).clamp(0.75, 2.5);
        Sizing {
            k,
            tick_font: (FontFamily::SansSerif, 14.0 * k).into_font(),
            desc_font: (FontFamily::SansSerif, 16.0 * k).into_font(),
        }
    }
    /// `v` pixels at 800×600, scaled.
    fn px(&self, v: f64) -> u32 {
        (v * self.k).round() as u32
    }
    /// The sans-serif font of point size `size` at 800×600, scaled.
    fn font(&self, size: f64) -> FontDesc<'static> {
        (FontFamily::SansSerif, size * self.k).into_font()
    }
    fn tick_len(&self) -> u32 {
        self.px(5.0)
    }
    fn margin(&self) -> u32 {
        self.px(14.0)
    }
    /// Height of the x label area (tick labels and axis description).
    fn xlab(&self) -> u32 {
        self.px(56.0)
    }
    /// Width of the widest tick label of `ticks`.
    fn labels_w(&self, ticks: &[f64], step: f64, scale: f64) -> u32 {
        ticks
            .iter()
            .map(|&v| {
                let s = fmt_tick(v, step, scale);
                self.tick_font
                    .box_size(&s)
                    .map(|b| b.0)
                    .unwrap_or(s.len() as u32 * self.px(8.0))
            })
            .max()
            .unwrap_or(0)
    }
    /// A label area: tick, gap, tick labels `lw` wide, gap, rotated axis description.
    fn label_area(&self, lw: u32) -> u32 {
        self.tick_len() + self.px(6.0) + lw + self.px(10.0) + self.px(22.0)
    }
}

/// The colour bar's ticks and widths.
struct BarLayout {
    ticks: Vec<f64>,
    step: f64,
    scale: f64,
    label_area: u32,
    width: u32,
}

/// The map chart's data ranges (grown to equal scales unless unrolled) and ticks.
struct MainLayout {
    xr: (f64, f64),
    yr: (f64, f64),
    xticks: Vec<f64>,
    xstep: f64,
    yticks: Vec<f64>,
    ystep: f64,
    ylab: u32,
}

/// Where the map chart landed in pixels.
struct MainDrawn {
    plot_area: PixelRect,
    px_x: (i32, i32),
    px_y: (i32, i32),
}

impl DrawCtx<'_> {
    /// Draw the map into `out`: the title, the map chart, the colour bar beside it and a
    /// note on triangles not shown.
    fn draw(&self, out: &Path) -> Result<Drawn, DrawError> {
        ensure_font()?;
        let (w, h) = (self.req.width, self.req.height);
        let sz = Sizing::new(w, h);
        let root = BitMapBackend::new(out, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let body = self.titled(&root, &sz)?;
        // height of both plotting areas (the bar is aligned with the map)
        let ph = (body.dim_in_pixel().1 as i32 - 2 * sz.margin() as i32 - sz.xlab() as i32).max(1);
        let bar_layout = self.bar_layout(&sz, ph, w);
        let (main, bar) = body.split_horizontally(w - bar_layout.width);
        let layout = self.main_layout(&sz, main.dim_in_pixel().0 as i32, ph);
        let main_drawn = self.draw_main(&main, &sz, &layout)?;
        let bar_area = self.draw_bar(&bar, &sz, &bar_layout)?;
        self.draw_note(&root, &sz, h)?;
        root.present()?;
        Ok(Drawn {
            xr: layout.xr,
            yr: layout.yr,
            plot_area: main_drawn.plot_area,
            bar_area,
            px_x: main_drawn.px_x,
            px_y: main_drawn.px_y,
        })
    }

    /// The title (mesh, quantity, time), shrunk to fit the width; returns the area below it.
    fn titled<'b>(&self, root: &Area<'b>, sz: &Sizing) -> Result<Area<'b>, DrawError> {
        let req = self.req;
        let title = format!(
            "{}: {} at t = {} s",
            req.mesh_id,
            quantity_name(req.quantity),
            fmt_time(req.time)
        );
        let mut title_size = 21.0;
        if let Ok((tw, _)) = sz.font(title_size).box_size(&title) {
            let room = req.width.saturating_sub(sz.px(12.0)).max(1);
            if tw > room {
                title_size *= room as f64 / tw as f64;
            }
        }
        root.margin(sz.px(8.0), 0, 0, 0)
            .titled(&title, sz.font(title_size).color(&BLACK))
            .map_err(DrawError::from)
    }

    /// The colour bar's ticks first, then its width from the widest label (at most a
    /// third of the image width `w`).
    fn bar_layout(&self, sz: &Sizing, ph: i32, w: u32) -> BarLayout {
        let (lo, hi) = self.bar_range;
        let (ticks, step) = nice_ticks(lo, hi, (ph / sz.px(45.0).max(1) as i32).max(2) as usize);
        let scale = lo.abs().max(hi.abs());
        let label_area = sz.label_area(sz.labels_w(&ticks, step, scale));
        let width = (sz.px(10.0) + sz.px(24.0) + label_area + sz.px(6.0)).min(w / 3);
        BarLayout {
            ticks,
            step,
            scale,
            label_area,
            width,
        }
    }

    /// The map chart's ranges and ticks for a chart `main_w` wide with plotting height
    /// `ph`. The y label area depends on the y labels, which (for equal scales) depend on
    /// the plot width: two passes settle it.
    fn main_layout(&self, sz: &Sizing, main_w: i32, ph: i32) -> MainLayout {
        let unrolled = matches!(self.proj, Projection::Unrolled { .. });
        let mut ylab = sz.px(84.0);
        let mut layout = None;
        for _ in 0..2 {
            let pw = (main_w - sz.margin() as i32 - sz.px(8.0) as i32 - ylab as i32).max(1);
            let (mut xr, mut yr) = (self.xr, self.yr);
            if !unrolled {
                let s = ((xr.1 - xr.0) / pw as f64).max((yr.1 - yr.0) / ph as f64);
                let grow = |r: (f64, f64), n: i32| {
                    let c = 0.5 * (r.0 + r.1);
                    (c - 0.5 * s * n as f64, c + 0.5 * s * n as f64)
                };
                xr = grow(xr, pw);
                yr = grow(yr, ph);
            }
            let (xticks, xstep) = if unrolled {
                let step = if pw >= 9 * sz.px(50.0) as i32 {
                    45.0
                } else {
                    90.0
                };
                let n = (360.0 / step) as i32;
                ((0..=n).map(|i| -180.0 + step * i as f64).collect(), step)
            } else {
                nice_ticks(xr.0, xr.1, (pw / sz.px(90.0).max(1) as i32).max(2) as usize)
            };
            let (yticks, ystep) =
                nice_ticks(yr.0, yr.1, (ph / sz.px(55.0).max(1) as i32).max(2) as usize);
            let yscale = yr.0.abs().max(yr.1.abs());
            ylab = sz.label_area(sz.labels_w(&yticks, ystep, yscale));
            layout = Some(MainLayout {
                xr,
                yr,
                xticks,
                xstep,
                yticks,
                ystep,
                ylab,
            });
        }
        layout.expect("two layout passes")
    }

    /// The map chart: every triangle filled in its colour, the axes and their labels.
    fn draw_main(
        &self,
        main: &Area<'_>,
        sz: &Sizing,
        l: &MainLayout,
    ) -> Result<MainDrawn, DrawError> {
        let (xr, yr) = (l.xr, l.yr);
        let (xstep, ystep) = (l.xstep, l.ystep);
        let xscale = xr.0.abs().max(xr.1.abs());
        let yscale = yr.0.abs().max(yr.1.abs());
        let xfmt = move |v: &f64| fmt_tick(*v, xstep, xscale);
        let yfmt = move |v: &f64| fmt_tick(*v, ystep, yscale);
        let mut chart = ChartBuilder::on(main)
            .margin(sz.margin())
            .margin_right(sz.px(8.0))
            .x_label_area_size(sz.xlab())
            .y_label_area_size(l.ylab)
            .build_cartesian_2d(
                Ticked::new(xr, l.xticks.clone()),
                Ticked::new(yr, l.yticks.clone()),
            )?;
        let (lo, hi) = self.bar_range;
        let values = self.req.values;
        // Each triangle is filled and outlined in its colour: plotters' polygon fill
        // leaves out the last scan line, which would otherwise show as hairlines.
        for (t, p) in self.polys {
            let c = rgb(colormap((values[*t] - lo) / (hi - lo)));
            let mut ring = p.clone();
            ring.push(p[0]);
            chart.draw_series([
                Polygon::new(p.clone(), c.filled()).into_dyn(),
                PathElement::new(ring, c.stroke_width(1)).into_dyn(),
            ])?;
        }
        let (xdesc, ydesc) = self.proj.labels();
        chart
            .configure_mesh()
            .disable_mesh()
            .set_all_tick_mark_size(sz.tick_len())
            .x_desc(xdesc)
            .y_desc(ydesc)
            .label_style(sz.tick_font.clone())
            .axis_desc_style(sz.desc_font.clone())
            .x_label_formatter(&xfmt)
            .y_label_formatter(&yfmt)
            .draw()?;
        let p0 = chart.backend_coord(&(xr.0, yr.0));
        let p1 = chart.backend_coord(&(xr.1, yr.1));
        Ok(MainDrawn {
            plot_area: rect_of(chart.plotting_area().get_pixel_range()),
            px_x: (p0.0, p1.0),
            px_y: (p0.1, p1.1),
        })
    }

    /// The colour bar, aligned with the map's plotting area, one pixel row per colour,
    /// with a thin frame; returns its strip's pixel rectangle.
    fn draw_bar(&self, bar: &Area<'_>, sz: &Sizing, b: &BarLayout) -> Result<PixelRect, DrawError> {
        let (lo, hi) = self.bar_range;
        let (bstep, bscale) = (b.step, b.scale);
        let bfmt = move |v: &f64| fmt_tick(*v, bstep, bscale);
        let mut bchart = ChartBuilder::on(bar)
            .margin_top(sz.margin())
            .margin_bottom(sz.margin())
            .margin_left(sz.px(10.0))
            .margin_right(sz.px(6.0))
            .x_label_area_size(sz.xlab())
            .right_y_label_area_size(b.label_area)
            .build_cartesian_2d(0f64..1f64, Ticked::new((lo, hi), b.ticks.clone()))?;
        let strip_area = bchart.plotting_area().strip_coord_spec();
        let (sw, sh) = strip_area.dim_in_pixel();
        let (sw, sh) = (sw as i32, sh as i32);
        for row in 0..sh {
            let t = if sh > 1 {
                1.0 - row as f64 / (sh - 1) as f64
            } else {
                0.5
            };
            strip_area.draw(&Rectangle::new(
                [(0, row), (sw, row + 1)],
                rgb(colormap(t)).filled(),
            ))?;
        }
        bchart
            .configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .x_labels(0)
            .set_all_tick_mark_size(sz.tick_len())
            .y_desc(bar_label(self.req.quantity, self.req.units))
            .label_style(sz.tick_font.clone())
            .axis_desc_style(sz.desc_font.clone())
            .y_label_formatter(&bfmt)
            .draw()?;
        let bar_area = rect_of(bchart.plotting_area().get_pixel_range());
        strip_area.draw(&Rectangle::new(
            [(0, 0), (sw - 1, sh - 1)],
            BLACK.stroke_width(1),
        ))?;
        Ok(bar_area)
    }

    /// A grey note at the bottom left on triangles not shown (end caps of an unrolled
    /// mesh, or triangles seen edge-on), if any.
    fn draw_note(&self, root: &Area<'_>, sz: &Sizing, h: u32) -> Result<(), DrawError> {
        let plural = |n: usize| if n == 1 { "" } else { "s" };
        let note = if self.hidden > 0 {
            format!(
                "{} end-cap triangle{} (normal along the axis) not shown",
                self.hidden,
                plural(self.hidden)
            )
        } else if self.edge_on > 0 {
            format!(
                "{} triangle{} seen edge-on (walls parallel to the view) not visible: see them with another --view",
                self.edge_on,
                plural(self.edge_on)
            )
        } else {
            return Ok(());
        };
        root.draw_text(
            &note,
            &sz.font(12.0).color(&RGBColor(90, 90, 90)),
            (sz.px(6.0) as i32, h as i32 - sz.px(16.0) as i32),
        )
        .map_err(DrawError::from)
    }
}

fn quantity_name(q: &str) -> String {
    match q {
        "heat_flux" => "heat flux".to_string(),
        other => other.to_string(),
    }
}

fn bar_label(q: &str, units: &str) -> String {
    let units = match (units, q) {
        ("", "temperature") => "K",
        ("", "heat_flux") => "W/m²",
        (u, _) => u,
    };
    if units.is_empty() {
        quantity_name(q)
    } else {
        format!("{} [{}]", quantity_name(q), units)
    }
}

fn fmt_time(t: f64) -> String {
    let a = t.abs();
    if t == 0.0 {
        "0".to_string()
    } else if (0.01..1e5).contains(&a) {
        format!("{t:.3}")
    } else {
        format!("{t:.3e}")
    }
}

/// Round tick positions in lo..=hi, about `n` of them, and their step.
fn nice_ticks(lo: f64, hi: f64, n: usize) -> (Vec<f64>, f64) {
    let span = hi - lo;
    let raw = span / n.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    let step = mag
        * if f <= 1.0 {
            1.0
        } else if f <= 2.0 {
            2.0
        } else if f <= 2.5 {
            2.5
        } else if f <= 5.0 {
            5.0
        } else {
            10.0
        };
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    let ticks = (first..=last)
        .map(|i| {
            let v = i as f64 * step;
            if v.abs() < step * 1e-9 {
                0.0
            } else {
                v.clamp(lo, hi)
            }
        })
        .collect();
    (ticks, step)
}

/// A tick label with as many decimals as the step needs; scientific for very large or
/// very small magnitudes.
fn fmt_tick(v: f64, step: f64, scale: f64) -> String {
    let v = if v.abs() < step * 1e-6 { 0.0 } else { v };
    if scale >= 1e5 || (scale > 0.0 && scale < 1e-3) {
        let digits = ((scale / step).log10().ceil().max(0.0) as usize).min(8);
        return format!("{v:.digits$e}");
    }
    let mut d = 0usize;
    while d < 10 {
        let x = step * 10f64.powi(d as i32);
        if (x - x.round()).abs() < 1e-6 * x.max(1.0) {
            break;
        }
        d += 1;
    }
    format!("{v:.d$}")
}
