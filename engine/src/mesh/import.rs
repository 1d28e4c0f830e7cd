//! STL import (ASCII and binary) and the mesh doctor (docs/physics.md#stl-import).
//!
//! INTERFACE (used by `setup`): keep these names and signatures.
//!
//! Reading goes through [`read_stl_triangles`] (format detection and parsing), then
//! [`transform_triangles`] (scale, rotate, translate), then [`doctor`] (weld, drop
//! zero-area and duplicate triangles, edge statistics, bounding box, warnings).
//! [`load_stl`] does all three.
//!
//! Format detection (docs/physics.md#stl-import): a file is binary when its size is exactly
//! `84 + 50 n`, with `n` the little-endian `u32` at byte 80, whatever its header says
//! (binary headers that start with `solid` are common). Anything else must be ASCII
//! STL: keywords are case-insensitive, `solid` and `endsolid` may carry a name or not,
//! and every solid of the file is read. STL stores single-precision numbers, so ASCII
//! coordinates are parsed as `f32` exactly like binary ones and then converted to
//! `f64`: the same mesh as ASCII and as binary gives the same [`RawMesh`].
//!
//! No input panics: every problem is a [`MeshError`] that names the file and says
//! what is wrong and where (triangle index, line number).

use std::collections::{HashMap, HashSet};
use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Transformations applied on load, in this order: scale, rotate, translate.
#[derive(Debug, Clone)]
pub struct LoadOptions {
    /// Scale factor applied to the STL coordinates first (`scale`; 1 for none).
    pub scale: f64,
    /// Rotation axis (any length > 0) and angle in degrees.
    pub rotate: Option<([f64; 3], f64)>,
    /// Translation applied last (m, `translate`).
    pub translate: [f64; 3],
    /// Weld distance (m); `None`: 1e-9 × bounding-box diagonal.
    pub weld_tolerance: Option<f64>,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            scale: 1.0,
            rotate: None,
            translate: [0.0; 3],
            weld_tolerance: None,
        }
    }
}

/// A welded, repaired triangle mesh: shared vertices and triangles indexing them.
#[derive(Debug, Clone, Default)]
pub struct RawMesh {
    /// Vertex positions (m), after the transformations and the weld.
    pub vertices: Vec<[f64; 3]>,
    /// Triangles as three indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
}

/// What the doctor found and repaired.
#[derive(Debug, Clone, Default)]
pub struct DoctorReport {
    /// The STL file read.
    pub file: PathBuf,
    /// "ascii" or "binary".
    pub format: String,
    /// Triangles in the file, before any repair.
    pub triangles_read: usize,
    /// Vertices before welding (three per triangle read).
    pub vertices_before_weld: usize,
    /// Vertices left after welding the ones closer than `weld_tolerance` (those of the kept triangles).
    pub vertices_after_weld: usize,
    /// Weld distance used (m): the case's `weld_tolerance`, or 1e-9 × the bounding-box diagonal.
    pub weld_tolerance: f64,
    /// Triangles dropped because their area is zero (after welding).
    pub zero_area_dropped: usize,
    /// Triangles dropped because they repeat another one's three vertices.
    pub duplicates_dropped: usize,
    /// Edges that belong to one triangle only (holes, open rims).
    pub open_edges: usize,
    /// Edges shared by more than two triangles.
    pub non_manifold_edges: usize,
    /// Edges whose two triangles run through them in the same direction (normals that disagree); contact is two-sided, so this changes no contact.
    pub inconsistent_winding_edges: usize,
    /// Lower corner of the axis-aligned bounding box (m), after the transformations.
    pub bbox_min: [f64; 3],
    /// Upper corner of the axis-aligned bounding box (m).
    pub bbox_max: [f64; 3],
    /// Human-readable warnings (units, open edges, ...).
    pub warnings: Vec<String>,
}

/// Errors of reading an STL file; every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The file is not a usable STL (malformed, empty, non-finite coordinates).
    #[error("{file}: {fault}")]
    Invalid {
        /// The STL file.
        file: PathBuf,
        /// What is wrong with it.
        fault: MeshFault,
    },
    /// The file could not be read (`cause` is in the message, not the error chain: printed
    /// once).
    #[error("{file}: cannot read: {cause}")]
    Io {
        /// The STL file.
        file: PathBuf,
        /// The operating system's error.
        cause: std::io::Error,
    },
}

/// One triangle of a triangle soup: three corners (m).
pub type Triangle = [[f64; 3]; 3];

/// Default weld tolerance, relative to the bounding-box diagonal.
pub const RELATIVE_WELD_TOLERANCE: f64 = 1e-9;

/// A mesh whose largest extent exceeds this (m) probably is in millimetres.
pub const MILLIMETRE_WARNING_EXTENT: f64 = 20.0;

/// A mesh whose largest extent is below this (m) probably was scaled twice.
pub const TINY_WARNING_EXTENT: f64 = 1e-3;

fn invalid(file: &Path, fault: MeshFault) -> MeshError {
    MeshError::Invalid {
        file: file.to_path_buf(),
        fault,
    }
}

/// What is wrong with the bytes of an STL file or with its triangles, without the file name.
/// Lines are 1-based, triangle and vertex indices 0-based.
#[derive(Debug, thiserror::Error)]
pub enum MeshFault {
    /// The file has no bytes.
    #[error("empty file: no triangles")]
    EmptyFile,
    /// A binary STL whose header declares no triangles.
    #[error("binary STL with 0 triangles: the mesh is empty")]
    BinaryWithoutTriangles,
    /// Not binary (the size does not match the declared count) and not valid ASCII.
    #[error("neither binary STL ({size}) nor valid ASCII STL ({ascii})")]
    Neither {
        /// Why it is not binary.
        size: SizeMismatch,
        /// Why it is not ASCII.
        ascii: Box<MeshFault>,
    },
    /// An ASCII STL with an error.
    #[error("ASCII STL: {0}")]
    Ascii(Box<MeshFault>),
    /// Not binary (size mismatch) and not starting with `solid`.
    #[error(
        "not an STL file: not binary STL ({0}; truncated or corrupt?) and not ASCII STL (does not start with `solid`)"
    )]
    NotStl(SizeMismatch),
    /// Shorter than a binary header and not starting with `solid`.
    #[error(
        "not an STL file: {0} bytes is too short for binary STL (at least 84 bytes) and it is not ASCII STL (does not start with `solid`)"
    )]
    TooShort(usize),
    /// The binary reader failed.
    #[error("binary STL: cannot read: {0}")]
    BinaryRead(std::io::Error),
    /// The binary reader failed on a triangle.
    #[error("binary STL: triangle {index}: {cause}")]
    BinaryTriangle {
        /// The triangle.
        index: usize,
        /// The reader's error.
        cause: std::io::Error,
    },
    /// A binary coordinate that is NaN or infinite.
    #[error(
        "triangle {triangle} (0-based), vertex {vertex}: non-finite coordinate {value} (byte offset {offset})"
    )]
    NonFiniteBinary {
        /// The triangle.
        triangle: usize,
        /// Its corner (0–2).
        vertex: usize,
        /// The value read.
        value: f32,
        /// Byte offset of the value in the file.
        offset: usize,
    },
    /// An ASCII keyword other than the one the grammar needs.
    #[error("line {line}: expected `{expected}`, found `{found}`")]
    Expected {
        /// Line of the token found.
        line: usize,
        /// The keyword (or keywords) the grammar needs.
        expected: &'static str,
        /// The token found.
        found: String,
    },
    /// Inside a solid, a token that neither starts a facet nor ends the solid.
    #[error("line {line}: expected `facet` or `endsolid`, found `{found}`")]
    ExpectedFacet {
        /// Line of the token found.
        line: usize,
        /// The token found.
        found: String,
    },
    /// The file ends where a keyword is needed.
    #[error("unexpected end of file after line {after}: expected `{expected}` (truncated?)")]
    EndBefore {
        /// The last line with a token.
        after: usize,
        /// The keyword needed.
        expected: &'static str,
    },
    /// A `solid` without `endsolid`.
    #[error("unexpected end of file: the solid opened at line {0} has no `endsolid` (truncated?)")]
    UnclosedSolid(usize),
    /// A vertex with fewer than three coordinates at the end of the file.
    #[error("line {line}: vertex has {found} coordinates, expected 3 (truncated?)")]
    ShortVertex {
        /// Line of the `vertex` keyword.
        line: usize,
        /// Coordinates found.
        found: usize,
    },
    /// A coordinate that does not parse.
    #[error("line {line}: vertex coordinate `{text}` is not a number")]
    NotANumber {
        /// Line of the coordinate.
        line: usize,
        /// Its text.
        text: String,
    },
    /// An ASCII coordinate that is NaN or infinite.
    #[error(
        "triangle {triangle} (0-based, line {line}), vertex {vertex}: non-finite coordinate `{text}`"
    )]
    NonFiniteAscii {
        /// The triangle.
        triangle: usize,
        /// Line of the coordinate.
        line: usize,
        /// Its corner.
        vertex: usize,
        /// Its text.
        text: String,
    },
    /// A facet with other than three vertices.
    #[error("line {line}: facet has {found} vertices; STL facets are triangles (3)")]
    NotATriangle {
        /// Line of the `facet` keyword.
        line: usize,
        /// Vertices found.
        found: usize,
    },
    /// Solids without any facet.
    #[error("no triangles: {0} solid(s) without any facet, the mesh is empty")]
    NoFacets(usize),
    /// `scale` not finite and positive.
    #[error("scale = {0}: must be a finite number > 0")]
    Scale(f64),
    /// `translate` not finite.
    #[error("translate = {0:?}: must be finite numbers")]
    Translate([f64; 3]),
    /// `rotate` with a non-finite axis or angle.
    #[error("rotate: axis {axis:?} and angle {degrees}° must be finite numbers")]
    RotateNotFinite {
        /// The axis given.
        axis: [f64; 3],
        /// The angle given (degrees).
        degrees: f64,
    },
    /// `rotate` about a zero axis.
    #[error("rotate: axis {0:?} has zero length; give a direction such as [0, 0, 1]")]
    ZeroAxis([f64; 3]),
    /// A corner that is not finite after scale, rotate and translate.
    #[error(
        "triangle {triangle} (0-based), vertex {vertex}: coordinate is not finite after scale/rotate/translate ({point:?})"
    )]
    NotFiniteAfterTransform {
        /// The triangle.
        triangle: usize,
        /// Its corner.
        vertex: usize,
        /// The transformed corner.
        point: [f64; 3],
    },
    /// No triangles to work on.
    #[error("no triangles: the mesh is empty")]
    Empty,
    /// More triangles than 32-bit vertex indices can address.
    #[error("{0} triangles is too many")]
    TooMany(usize),
    /// A corner with a NaN or infinite coordinate.
    #[error("triangle {triangle} (0-based): non-finite coordinate {corners:?}")]
    NonFinite {
        /// The triangle.
        triangle: usize,
        /// Its corners.
        corners: Triangle,
    },
    /// A weld tolerance that is negative or not finite.
    #[error("weld tolerance {0} m: must be a finite number ≥ 0")]
    WeldTolerance(f64),
    /// Every triangle has zero area at the weld tolerance.
    #[error("no triangles left: all {count} triangles have zero area (tolerance {tolerance:e} m)")]
    AllZeroArea {
        /// Triangles read.
        count: usize,
        /// The weld tolerance (m).
        tolerance: f64,
    },
}

/// A binary STL's size against the size its declared triangle count needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SizeMismatch {
    /// Bytes in the file.
    pub len: usize,
    /// Triangles the header declares.
    pub declared: u32,
}

impl std::fmt::Display for SizeMismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.declared;
        write!(
            f,
            "the header declares {n} triangles, so the file should be 84 + 50 × {n} = {} bytes, but it has {} bytes",
            84u64 + 50u64 * u64::from(n),
            self.len
        )
    }
}

/// Read an STL file, apply `opts`, run the doctor.
pub fn load_stl(path: &Path, opts: &LoadOptions) -> Result<(RawMesh, DoctorReport), MeshError> {
    let (mut triangles, format) = read_stl_triangles(path)?;
    transform_triangles(&mut triangles, opts).map_err(|m| invalid(path, m))?;
    let (mesh, mut report) =
        doctor(&triangles, opts.weld_tolerance).map_err(|m| invalid(path, m))?;
    report.file = path.to_path_buf();
    report.format = format.to_string();
    Ok((mesh, report))
}

/// The mesh doctor on its own: [`load_stl`] with default options, the report as text
/// (what `thermogran mesh-info FILE.stl` prints).
pub fn mesh_info(path: &Path) -> Result<String, MeshError> {
    let (_, report) = load_stl(path, &LoadOptions::default())?;
    Ok(report.to_string())
}

// ------------------------------------------------------------------------------------
// Reading
// ------------------------------------------------------------------------------------

/// Read the triangles of an STL file (m as written, `f32` converted to `f64`, `-0.0`
/// canonicalised to `0.0`) and the detected format (`"ascii"` or `"binary"`).
pub fn read_stl_triangles(path: &Path) -> Result<(Vec<Triangle>, &'static str), MeshError> {
    let bytes = std::fs::read(path).map_err(|cause| MeshError::Io {
        file: path.to_path_buf(),
        cause,
    })?;
    parse_stl_bytes(&bytes).map_err(|m| invalid(path, m))
}

/// Parse the bytes of an STL file; see the module documentation for the rules. The
/// error is a message without the file name.
pub fn parse_stl_bytes(bytes: &[u8]) -> Result<(Vec<Triangle>, &'static str), MeshFault> {
    if bytes.is_empty() {
        return Err(MeshFault::EmptyFile);
    }
    let declared = binary_count(bytes);
    if let Some(n) = declared {
        let expected = 84u64 + 50u64 * u64::from(n);
        if bytes.len() as u64 == expected {
            if n == 0 {
                return Err(MeshFault::BinaryWithoutTriangles);
            }
            return parse_binary(bytes).map(|t| (t, "binary"));
        }
    }
    let looks_ascii = starts_with_solid(bytes);
    match (looks_ascii, declared) {
        (true, _) => match parse_ascii(bytes) {
            Ok(t) => Ok((t, "ascii")),
            Err(e) => match declared {
                Some(n) if !is_text(bytes) => Err(MeshFault::Neither {
                    size: SizeMismatch {
                        len: bytes.len(),
                        declared: n,
                    },
                    ascii: Box::new(e),
                }),
                _ => Err(MeshFault::Ascii(Box::new(e))),
            },
        },
        (false, Some(n)) => Err(MeshFault::NotStl(SizeMismatch {
            len: bytes.len(),
            declared: n,
        })),
        (false, None) => Err(MeshFault::TooShort(bytes.len())),
    }
}

/// The triangle count at byte 80 of a binary STL, if the file is long enough.
fn binary_count(bytes: &[u8]) -> Option<u32> {
    let b = bytes.get(80..84)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

fn is_text(bytes: &[u8]) -> bool {
    std::str::from_utf8(bytes).is_ok() && !bytes.contains(&0)
}

fn strip_bom(text: &str) -> &str {
    text.strip_prefix('\u{feff}').unwrap_or(text)
}

fn starts_with_solid(bytes: &[u8]) -> bool {
    let head = &bytes[..bytes.len().min(512)];
    let text = String::from_utf8_lossy(head);
    let first = strip_bom(&text).split_whitespace().next().unwrap_or("");
    first.eq_ignore_ascii_case("solid")
}

/// f32 → f64 with `-0.0` → `0.0`.
fn canon(x: f32) -> f64 {
    f64::from(x) + 0.0
}

fn parse_binary(bytes: &[u8]) -> Result<Vec<Triangle>, MeshFault> {
    // stl_io decides the format from the header (`solid ...` means ASCII to it); the
    // size already says binary, so hand it a copy with a neutral header.
    let mut copy = bytes.to_vec();
    for b in copy.iter_mut().take(80) {
        *b = 0;
    }
    let mut cursor = std::io::Cursor::new(copy);
    let reader = stl_io::create_stl_reader(&mut cursor).map_err(MeshFault::BinaryRead)?;
    let mut out = Vec::new();
    for (i, t) in reader.enumerate() {
        let t = t.map_err(|cause| MeshFault::BinaryTriangle { index: i, cause })?;
        let mut tri = [[0.0; 3]; 3];
        for (k, v) in t.vertices.iter().enumerate() {
            for (a, &x) in v.0.iter().enumerate() {
                if !x.is_finite() {
                    return Err(MeshFault::NonFiniteBinary {
                        triangle: i,
                        vertex: k,
                        value: x,
                        offset: 84 + 50 * i + 12 + 12 * k + 4 * a,
                    });
                }
                tri[k][a] = canon(x);
            }
        }
        out.push(tri);
    }
    Ok(out)
}

/// A word of an ASCII STL and the line it stands on (from 1).
struct Tok<'a> {
    line: usize,
    text: &'a str,
}

/// The words of an ASCII STL with a read position `i`.
struct AsciiReader<'a> {
    toks: Vec<Tok<'a>>,
    i: usize,
    /// The line of the last word (1 for an empty text).
    last_line: usize,
}

impl<'a> AsciiReader<'a> {
    /// The words of `text`, whose lines end with `\n` or `\r\n` (old files may use a bare
    /// `\r`).
    fn new(text: &'a str) -> Self {
        let lines: Vec<&str> = if text.contains('\n') {
            text.lines().collect()
        } else {
            text.split('\r').collect()
        };
        let mut toks = Vec::new();
        for (i, line) in lines.iter().enumerate() {
            for t in line.split_whitespace() {
                toks.push(Tok {
                    line: i + 1,
                    text: t,
                });
            }
        }
        let last_line = toks.last().map_or(1, |t| t.line);
        Self {
            toks,
            i: 0,
            last_line,
        }
    }

    /// The word at the read position.
    fn current(&self) -> Option<&Tok<'a>> {
        self.toks.get(self.i)
    }

    /// Whether the word at the read position is the keyword `k` (in any case).
    fn at(&self, k: &str) -> bool {
        self.current()
            .is_some_and(|t| t.text.eq_ignore_ascii_case(k))
    }

    /// Past the `solid` or `endsolid` at the read position and its name: the rest of its
    /// line, up to a keyword of `next` that starts the next item when everything is on
    /// one line.
    fn skip_name(&mut self, next: &[&str]) {
        let line = self.current().map_or(0, |t| t.line);
        self.i += 1;
        while self
            .current()
            .is_some_and(|t| t.line == line && !next.iter().any(|k| t.text.eq_ignore_ascii_case(k)))
        {
            self.i += 1;
        }
    }

    /// Past the keyword `k`, which must be at the read position.
    fn expect(&mut self, k: &'static str) -> Result<(), MeshFault> {
        match self.current() {
            Some(t) if t.text.eq_ignore_ascii_case(k) => {
                self.i += 1;
                Ok(())
            }
            Some(t) => Err(MeshFault::Expected {
                line: t.line,
                expected: k,
                found: t.text.to_string(),
            }),
            None => Err(MeshFault::EndBefore {
                after: self.last_line,
                expected: k,
            }),
        }
    }

    /// One `solid … endsolid`, its facets appended to `out`.
    fn solid(&mut self, out: &mut Vec<Triangle>) -> Result<(), MeshFault> {
        let Some(t) = self.current() else {
            return Ok(());
        };
        if !t.text.eq_ignore_ascii_case("solid") {
            return Err(MeshFault::Expected {
                line: t.line,
                expected: "solid",
                found: t.text.to_string(),
            });
        }
        let solid_line = t.line;
        self.skip_name(&["facet", "endsolid"]);
        loop {
            let Some(t) = self.current() else {
                return Err(MeshFault::UnclosedSolid(solid_line));
            };
            if t.text.eq_ignore_ascii_case("endsolid") {
                self.skip_name(&["solid"]);
                return Ok(());
            }
            if !t.text.eq_ignore_ascii_case("facet") {
                return Err(MeshFault::ExpectedFacet {
                    line: t.line,
                    found: t.text.to_string(),
                });
            }
            let tri = self.facet(out.len())?;
            out.push(tri);
        }
    }

    /// One `facet [normal n n n] outer loop vertex … ×3 endloop endfacet` (the read
    /// position at `facet`), triangle number `index` of the file. The normal is
    /// recomputed from the vertices; its three numbers are skipped.
    fn facet(&mut self, index: usize) -> Result<Triangle, MeshFault> {
        let facet_line = self.current().map_or(0, |t| t.line);
        self.i += 1;
        if self.at("normal") {
            self.i += 1;
            let mut n = 0;
            while n < 3 && self.current().is_some() && !self.at("outer") {
                self.i += 1;
                n += 1;
            }
        }
        self.expect("outer")?;
        self.expect("loop")?;
        let mut tri = [[0.0; 3]; 3];
        let mut nv = 0usize;
        while self.at("vertex") {
            let p = self.vertex(index, nv)?;
            if nv < 3 {
                tri[nv] = p;
            }
            nv += 1;
        }
        if nv != 3 {
            return Err(MeshFault::NotATriangle {
                line: facet_line,
                found: nv,
            });
        }
        self.expect("endloop")?;
        self.expect("endfacet")?;
        Ok(tri)
    }

    /// One `vertex x y z` (the read position at `vertex`), vertex `nv` of triangle
    /// `index`: three finite single-precision numbers.
    fn vertex(&mut self, index: usize, nv: usize) -> Result<[f64; 3], MeshFault> {
        let vline = self.current().map_or(0, |t| t.line);
        self.i += 1;
        let mut p = [0.0f64; 3];
        for (a, slot) in p.iter_mut().enumerate() {
            let Some(c) = self.current() else {
                return Err(MeshFault::ShortVertex {
                    line: vline,
                    found: a,
                });
            };
            let x: f32 = c.text.parse().map_err(|_| MeshFault::NotANumber {
                line: c.line,
                text: c.text.to_string(),
            })?;
            if !x.is_finite() {
                return Err(MeshFault::NonFiniteAscii {
                    triangle: index,
                    line: c.line,
                    vertex: nv,
                    text: c.text.to_string(),
                });
            }
            *slot = canon(x);
            self.i += 1;
        }
        Ok(p)
    }
}

/// A tolerant ASCII STL parser: case-insensitive keywords, optional solid names,
/// any number of solids, any whitespace layout. Returns a message naming the line.
fn parse_ascii(bytes: &[u8]) -> Result<Vec<Triangle>, MeshFault> {
    let text = String::from_utf8_lossy(bytes);
    let mut r = AsciiReader::new(strip_bom(&text));
    let mut out: Vec<Triangle> = Vec::new();
    let mut solids = 0usize;
    while r.current().is_some() {
        solids += 1;
        r.solid(&mut out)?;
    }
    if solids == 0 || out.is_empty() {
        return Err(MeshFault::NoFacets(solids));
    }
    Ok(out)
}

// ------------------------------------------------------------------------------------
// Transformations
// ------------------------------------------------------------------------------------

/// Cosine and sine of an angle in degrees, exact for multiples of 90°.
fn cos_sin_deg(deg: f64) -> (f64, f64) {
    let r = deg.rem_euclid(360.0);
    if r == 0.0 {
        (1.0, 0.0)
    } else if r == 90.0 {
        (0.0, 1.0)
    } else if r == 180.0 {
        (-1.0, 0.0)
    } else if r == 270.0 {
        (0.0, -1.0)
    } else {
        let t = deg.to_radians();
        (t.cos(), t.sin())
    }
}

/// Rotate `p` about the unit axis `k` (Rodrigues' formula).
fn rodrigues(p: [f64; 3], k: [f64; 3], cos: f64, sin: f64) -> [f64; 3] {
    let kxp = cross(k, p);
    let kdp = dot(k, p);
    [
        p[0] * cos + kxp[0] * sin + k[0] * kdp * (1.0 - cos),
        p[1] * cos + kxp[1] * sin + k[1] * kdp * (1.0 - cos),
        p[2] * cos + kxp[2] * sin + k[2] * kdp * (1.0 - cos),
    ]
}

/// Apply `opts` to every corner: scale, then rotate about the origin (axis and
/// degrees, right-hand rule), then translate. Checks the options (scale finite and
/// positive, axis finite and non-zero, finite angle and translation) and that the
/// result is finite. `-0.0` results are canonicalised to `0.0`.
pub fn transform_triangles(
    triangles: &mut [Triangle],
    opts: &LoadOptions,
) -> Result<(), MeshFault> {
    let s = opts.scale;
    if !(s.is_finite() && s > 0.0) {
        return Err(MeshFault::Scale(s));
    }
    if opts.translate.iter().any(|x| !x.is_finite()) {
        return Err(MeshFault::Translate(opts.translate));
    }
    let rot = match opts.rotate {
        None => None,
        Some((axis, deg)) => {
            if axis.iter().any(|x| !x.is_finite()) || !deg.is_finite() {
                return Err(MeshFault::RotateNotFinite { axis, degrees: deg });
            }
            let n = norm(axis);
            if !(n > 0.0 && n.is_finite()) {
                return Err(MeshFault::ZeroAxis(axis));
            }
            let k = [axis[0] / n, axis[1] / n, axis[2] / n];
            let (c, sn) = cos_sin_deg(deg);
            Some((k, c, sn))
        }
    };
    let t = opts.translate;
    for (i, tri) in triangles.iter_mut().enumerate() {
        for (k, p) in tri.iter_mut().enumerate() {
            let mut q = [p[0] * s, p[1] * s, p[2] * s];
            if let Some((axis, c, sn)) = rot {
                q = rodrigues(q, axis, c, sn);
            }
            q = [q[0] + t[0] + 0.0, q[1] + t[1] + 0.0, q[2] + t[2] + 0.0];
            if q.iter().any(|x| !x.is_finite()) {
                return Err(MeshFault::NotFiniteAfterTransform {
                    triangle: i,
                    vertex: k,
                    point: q,
                });
            }
            *p = q;
        }
    }
    Ok(())
}

// ------------------------------------------------------------------------------------
// The doctor
// ------------------------------------------------------------------------------------

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// Area of the triangle `a b c`.
pub fn triangle_area(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    0.5 * norm(cross(sub(b, a), sub(c, a)))
}

/// Unit normal of `a b c` by the right-hand rule (zero for a degenerate triangle).
pub fn triangle_normal(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    let n = cross(sub(b, a), sub(c, a));
    let l = norm(n);
    if l > 0.0 && l.is_finite() {
        [n[0] / l, n[1] / l, n[2] / l]
    } else {
        [0.0; 3]
    }
}

/// Bounding box of points; `None` when there are none.
pub fn bounding_box(points: impl IntoIterator<Item = [f64; 3]>) -> Option<([f64; 3], [f64; 3])> {
    let mut it = points.into_iter();
    let first = it.next()?;
    let (mut lo, mut hi) = (first, first);
    for p in it {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    Some((lo, hi))
}

/// Edge statistics of an indexed mesh.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EdgeStats {
    /// Distinct undirected edges.
    pub edges: usize,
    /// Edges used by exactly one triangle (boundary of an open surface).
    pub open: usize,
    /// Edges used by three triangles or more.
    pub non_manifold: usize,
    /// Edges shared by exactly two triangles that traverse them in the same direction.
    pub inconsistent_winding: usize,
}

/// Count open, non-manifold and inconsistently wound edges. Triangles that index past
/// the vertex list are counted like any other (only indices matter here).
pub fn edge_stats(triangles: &[[u32; 3]]) -> EdgeStats {
    // Per undirected edge (low, high): (uses, uses traversing it low → high).
    let mut map: HashMap<(u32, u32), (u32, u32)> = HashMap::with_capacity(triangles.len() * 2);
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if a == b {
                continue;
            }
            let e = map.entry((a.min(b), a.max(b))).or_insert((0, 0));
            e.0 += 1;
            if a < b {
                e.1 += 1;
            }
        }
    }
    let mut s = EdgeStats {
        edges: map.len(),
        ..EdgeStats::default()
    };
    for &(uses, forward) in map.values() {
        match uses {
            1 => s.open += 1,
            2 => {
                if forward != 1 {
                    s.inconsistent_winding += 1
                }
            }
            _ => s.non_manifold += 1,
        }
    }
    s
}

/// Welds points within `tol` of an earlier representative, in first-occurrence order.
struct Welder {
    tol: f64,
    grid: HashMap<[i64; 3], Vec<u32>>,
    exact: HashMap<[u64; 3], u32>,
    points: Vec<[f64; 3]>,
}

impl Welder {
    fn new(tol: f64) -> Self {
        Welder {
            tol,
            grid: HashMap::new(),
            exact: HashMap::new(),
            points: Vec::new(),
        }
    }

    fn cell(&self, p: [f64; 3]) -> [i64; 3] {
        // `as` saturates for huge values: no overflow, at worst a crowded cell.
        [
            (p[0] / self.tol).floor() as i64,
            (p[1] / self.tol).floor() as i64,
            (p[2] / self.tol).floor() as i64,
        ]
    }

    fn insert(&mut self, p: [f64; 3]) -> u32 {
        if self.tol <= 0.0 {
            let key = [p[0].to_bits(), p[1].to_bits(), p[2].to_bits()];
            let next = self.points.len() as u32;
            let id = *self.exact.entry(key).or_insert(next);
            if id == next {
                self.points.push(p);
            }
            return id;
        }
        let c = self.cell(p);
        let tol2 = self.tol * self.tol;
        let mut best: Option<u32> = None;
        for dx in -1i64..=1 {
            for dy in -1i64..=1 {
                for dz in -1i64..=1 {
                    let key = [
                        c[0].saturating_add(dx),
                        c[1].saturating_add(dy),
                        c[2].saturating_add(dz),
                    ];
                    if let Some(list) = self.grid.get(&key) {
                        for &id in list {
                            let q = self.points[id as usize];
                            let d = sub(p, q);
                            if dot(d, d) <= tol2 && best.is_none_or(|b| id < b) {
                                best = Some(id);
                            }
                        }
                    }
                }
            }
        }
        if let Some(id) = best {
            return id;
        }
        let id = self.points.len() as u32;
        self.points.push(p);
        self.grid.entry(c).or_default().push(id);
        id
    }
}

/// The mesh doctor on a triangle soup (m): weld corners within `weld_tolerance`
/// (`None`: [`RELATIVE_WELD_TOLERANCE`] × bounding-box diagonal), drop zero-area
/// triangles (area ≤ tolerance², or two corners welded together) and duplicates (the
/// same three vertices in any order or winding; the first is kept), remove vertices no
/// kept triangle uses, then count edges, compute the bounding box and write warnings.
/// `file` and `format` of the report are left empty. Errors: bad tolerance, no
/// triangles left, more than `u32::MAX` vertices.
pub fn doctor(
    triangles: &[Triangle],
    weld_tolerance: Option<f64>,
) -> Result<(RawMesh, DoctorReport), MeshFault> {
    let tol = soup_tolerance(triangles, weld_tolerance)?;
    let (indexed, welded) = weld(triangles, tol);
    let vertices_before_weld = {
        let mut exact = HashSet::with_capacity(triangles.len());
        for p in triangles.iter().flatten() {
            exact.insert([p[0].to_bits(), p[1].to_bits(), p[2].to_bits()]);
        }
        exact.len()
    };
    let (mut kept, zero_area, duplicates) = drop_bad_triangles(indexed, &welded, tol);
    if kept.is_empty() {
        return Err(MeshFault::AllZeroArea {
            count: triangles.len(),
            tolerance: tol,
        });
    }
    let vertices = compact_vertices(&mut kept, &welded);
    let stats = edge_stats(&kept);
    let (bmin, bmax) = bounding_box(vertices.iter().copied()).unwrap_or(([0.0; 3], [0.0; 3]));

    let mut report = DoctorReport {
        file: PathBuf::new(),
        format: String::new(),
        triangles_read: triangles.len(),
        vertices_before_weld,
        vertices_after_weld: vertices.len(),
        weld_tolerance: tol,
        zero_area_dropped: zero_area,
        duplicates_dropped: duplicates,
        open_edges: stats.open,
        non_manifold_edges: stats.non_manifold,
        inconsistent_winding_edges: stats.inconsistent_winding,
        bbox_min: bmin,
        bbox_max: bmax,
        warnings: Vec::new(),
    };
    report.warnings = warnings(&report);
    Ok((
        RawMesh {
            vertices,
            triangles: kept,
        },
        report,
    ))
}

/// The weld tolerance of a soup (m), after checking it: some triangles, not more than
/// `u32::MAX` corners, every coordinate finite, and a given tolerance finite and ≥ 0
/// (`None`: [`RELATIVE_WELD_TOLERANCE`] × bounding-box diagonal).
fn soup_tolerance(triangles: &[Triangle], weld_tolerance: Option<f64>) -> Result<f64, MeshFault> {
    if triangles.is_empty() {
        return Err(MeshFault::Empty);
    }
    if triangles.len() > (u32::MAX / 3) as usize {
        return Err(MeshFault::TooMany(triangles.len()));
    }
    for (i, t) in triangles.iter().enumerate() {
        if t.iter().flatten().any(|x| !x.is_finite()) {
            return Err(MeshFault::NonFinite {
                triangle: i,
                corners: *t,
            });
        }
    }
    let Some((lo, hi)) = bounding_box(triangles.iter().flatten().copied()) else {
        return Err(MeshFault::Empty);
    };
    match weld_tolerance {
        None => Ok(RELATIVE_WELD_TOLERANCE * norm(sub(hi, lo))),
        Some(t) if t.is_finite() && t >= 0.0 => Ok(t),
        Some(t) => Err(MeshFault::WeldTolerance(t)),
    }
}

/// The corners welded within `tol`: the triangles as indices into the welded points,
/// and the points (each the first corner of its group).
fn weld(triangles: &[Triangle], tol: f64) -> (Vec<[u32; 3]>, Vec<[f64; 3]>) {
    let mut welder = Welder::new(tol);
    let mut indexed: Vec<[u32; 3]> = Vec::with_capacity(triangles.len());
    for t in triangles {
        indexed.push([
            welder.insert(t[0]),
            welder.insert(t[1]),
            welder.insert(t[2]),
        ]);
    }
    (indexed, welder.points)
}

/// The welded triangles without the zero-area ones (two corners welded together, or
/// area ≤ `tol²`) and the duplicates (the same three vertices in any order; the first is
/// kept); with the counts of both dropped.
fn drop_bad_triangles(
    indexed: Vec<[u32; 3]>,
    welded: &[[f64; 3]],
    tol: f64,
) -> (Vec<[u32; 3]>, usize, usize) {
    let mut zero_area = 0usize;
    let mut duplicates = 0usize;
    let mut seen: HashSet<[u32; 3]> = HashSet::with_capacity(indexed.len());
    let mut kept: Vec<[u32; 3]> = Vec::with_capacity(indexed.len());
    for t in indexed {
        let [a, b, c] = t;
        let degenerate = a == b || b == c || a == c || {
            let p = |i: u32| welded.get(i as usize).copied().unwrap_or([0.0; 3]);
            triangle_area(p(a), p(b), p(c)) <= tol * tol
        };
        if degenerate {
            zero_area += 1;
            continue;
        }
        let mut key = t;
        key.sort_unstable();
        if !seen.insert(key) {
            duplicates += 1;
            continue;
        }
        kept.push(t);
    }
    (kept, zero_area, duplicates)
}

/// The vertices the kept triangles use, in their first-occurrence order, the triangles'
/// indices renumbered to them.
fn compact_vertices(kept: &mut [[u32; 3]], welded: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let mut remap = vec![u32::MAX; welded.len()];
    let mut vertices = Vec::new();
    for t in kept.iter_mut() {
        for i in t.iter_mut() {
            // every index is one the welder returned, below welded.len()
            let slot = &mut remap[*i as usize];
            if *slot == u32::MAX {
                *slot = vertices.len() as u32;
                vertices.push(welded[*i as usize]);
            }
            *i = *slot;
        }
    }
    vertices
}

fn warnings(r: &DoctorReport) -> Vec<String> {
    let mut w = Vec::new();
    let ext = r.extent();
    let largest = ext.iter().cloned().fold(0.0, f64::max);
    if largest > MILLIMETRE_WARNING_EXTENT {
        w.push(format!(
            "largest extent {largest} m is above {MILLIMETRE_WARNING_EXTENT} m: looks like \
             millimetres: use scale = 0.001 (inches: scale = 0.0254)"
        ));
    } else if largest < TINY_WARNING_EXTENT {
        w.push(format!(
            "largest extent {largest} m is below {TINY_WARNING_EXTENT} m: check the units \
             (scaled twice?)"
        ));
    }
    if r.open_edges > 0 {
        w.push(format!(
            "{} open edges (used by one triangle): the surface is not closed (expected for \
             plates, open boxes, hoppers)",
            r.open_edges
        ));
    }
    if r.non_manifold_edges > 0 {
        w.push(format!(
            "{} non-manifold edges (used by three triangles or more)",
            r.non_manifold_edges
        ));
    }
    if r.inconsistent_winding_edges > 0 {
        w.push(format!(
            "{} edges with inconsistent winding (two triangles traverse the edge in the same \
             direction): normals of neighbours disagree (contact is two-sided, but outward \
             normals are unreliable)",
            r.inconsistent_winding_edges
        ));
    }
    if r.zero_area_dropped > 0 {
        w.push(format!(
            "{} zero-area triangles dropped",
            r.zero_area_dropped
        ));
    }
    if r.duplicates_dropped > 0 {
        w.push(format!(
            "{} duplicate triangles dropped",
            r.duplicates_dropped
        ));
    }
    w
}

impl DoctorReport {
    /// Triangles in the repaired mesh.
    pub fn triangles_kept(&self) -> usize {
        self.triangles_read
            .saturating_sub(self.zero_area_dropped)
            .saturating_sub(self.duplicates_dropped)
    }

    /// Size of the bounding box along x, y, z (m).
    pub fn extent(&self) -> [f64; 3] {
        [
            self.bbox_max[0] - self.bbox_min[0],
            self.bbox_max[1] - self.bbox_min[1],
            self.bbox_max[2] - self.bbox_min[2],
        ]
    }
}

fn fmt3(v: [f64; 3]) -> String {
    format!("({:.6}, {:.6}, {:.6})", v[0], v[1], v[2])
}

impl fmt::Display for DoctorReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "mesh report: {}", self.file.display())?;
        writeln!(f, "  format:            {}", self.format)?;
        writeln!(f, "  triangles read:    {}", self.triangles_read)?;
        writeln!(
            f,
            "  dropped:           {} zero-area, {} duplicate",
            self.zero_area_dropped, self.duplicates_dropped
        )?;
        writeln!(f, "  triangles kept:    {}", self.triangles_kept())?;
        writeln!(
            f,
            "  vertices:          {} distinct read, {} after weld (tolerance {:.3e} m)",
            self.vertices_before_weld, self.vertices_after_weld, self.weld_tolerance
        )?;
        writeln!(
            f,
            "  edges:             {} open, {} non-manifold, {} inconsistent winding",
            self.open_edges, self.non_manifold_edges, self.inconsistent_winding_edges
        )?;
        writeln!(f, "  bbox min (m):      {}", fmt3(self.bbox_min))?;
        writeln!(f, "  bbox max (m):      {}", fmt3(self.bbox_max))?;
        writeln!(f, "  size (m):          {}", fmt3(self.extent()))?;
        if self.warnings.is_empty() {
            writeln!(f, "  warnings:          none")?;
        } else {
            writeln!(f, "  warnings:")?;
            for w in &self.warnings {
                writeln!(f, "    - {w}")?;
            }
        }
        Ok(())
    }
}

// ------------------------------------------------------------------------------------
// Writing
// ------------------------------------------------------------------------------------

fn corners(mesh: &RawMesh, t: &[u32; 3]) -> std::io::Result<[[f64; 3]; 3]> {
    let mut out = [[0.0; 3]; 3];
    for (k, &i) in t.iter().enumerate() {
        out[k] = *mesh.vertices.get(i as usize).ok_or_else(|| {
            std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!(
                    "triangle {t:?} indexes vertex {i}, but there are {} vertices",
                    mesh.vertices.len()
                ),
            )
        })?;
    }
    Ok(out)
}

/// Write `mesh` as binary STL: an 80-byte header `thermogran: NAME` (never starting
/// with `solid`), the count, and per triangle the computed unit normal, the corners
/// (as `f32`) and a zero attribute.
pub fn write_binary_stl(path: &Path, mesh: &RawMesh, name: &str) -> std::io::Result<()> {
    let count = u32::try_from(mesh.triangles.len()).map_err(|_| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "too many triangles for binary STL",
        )
    })?;
    let mut buf = Vec::with_capacity(84 + 50 * mesh.triangles.len());
    let mut header = [0u8; 80];
    let text = format!("thermogran: {name}");
    for (h, b) in header.iter_mut().zip(text.bytes()) {
        *h = b;
    }
    buf.extend_from_slice(&header);
    buf.extend_from_slice(&count.to_le_bytes());
    for t in &mesh.triangles {
        let [a, b, c] = corners(mesh, t)?;
        let n = triangle_normal(a, b, c);
        for x in n.iter().chain(a.iter()).chain(b.iter()).chain(c.iter()) {
            buf.extend_from_slice(&(*x as f32).to_le_bytes());
        }
        buf.extend_from_slice(&0u16.to_le_bytes());
    }
    std::fs::write(path, buf)
}

/// Write `mesh` as one ASCII STL solid named `name` (whitespace replaced by `_`).
/// Numbers are written as the shortest text that reads back to the same `f32`.
pub fn write_ascii_stl(path: &Path, mesh: &RawMesh, name: &str) -> std::io::Result<()> {
    let name: String = name
        .chars()
        .map(|c| if c.is_whitespace() { '_' } else { c })
        .collect();
    let mut s = String::new();
    s.push_str(&format!("solid {name}\n"));
    for t in &mesh.triangles {
        let [a, b, c] = corners(mesh, t)?;
        let n = triangle_normal(a, b, c);
        let v = |p: [f64; 3]| format!("{:e} {:e} {:e}", p[0] as f32, p[1] as f32, p[2] as f32);
        s.push_str(&format!("  facet normal {}\n    outer loop\n", v(n)));
        for p in [a, b, c] {
            s.push_str(&format!("      vertex {}\n", v(p)));
        }
        s.push_str("    endloop\n  endfacet\n");
    }
    s.push_str(&format!("endsolid {name}\n"));
    let mut f = std::fs::File::create(path)?;
    f.write_all(s.as_bytes())?;
    f.flush()
}
