//! Particle snapshots in VTK's XML formats, which ParaView opens directly.
//!
//! * [`write_vtu`] writes one snapshot as an UnstructuredGrid (`.vtu`): every particle is a
//!   vertex cell (cell type 1), and each [`Field`] becomes a point-data array.
//! * [`PvdSeries`] keeps a ParaView collection (`.pvd`) listing the snapshots with their
//!   times, so ParaView plays them as one time series.
//!
//! # Encoding
//! Arrays are stored inline with `format="binary"`, which VTK defines as base64 text of
//! `[header][data]`, uncompressed. The file declares `header_type="UInt64"`, so the header is
//! one little-endian `u64` holding the byte length of the data that follows; the data is raw
//! little-endian (`byte_order="LittleEndian"`). Floating-point values therefore round-trip
//! bit for bit. Points and vectors are written with three components, z = 0.
//!
//! Array types: `Float64` for points, [`PointData::Scalar`] and [`PointData::Vector`];
//! `Int32` for [`PointData::Int`]; `Int64` for cell connectivity and offsets; `UInt8` for
//! cell types.
//!
//! Every file is written whole or not at all, through [`write_atomic`].

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use base64::engine::general_purpose::STANDARD as BASE64;
use base64::write::EncoderWriter;
use glam::DVec2;

use crate::output::atomic::write_atomic;

/// The values of one point-data array, one entry per point.
#[derive(Debug, Clone, Copy)]
pub enum PointData<'a> {
    /// One `f64` per point (`Float64`, one component).
    Scalar(&'a [f64]),
    /// One 2D vector per point (`Float64`, three components with z = 0).
    Vector(&'a [DVec2]),
    /// One `i32` per point (`Int32`, one component), e.g. a particle kind or id.
    Int(&'a [i32]),
}

impl PointData<'_> {
    /// Number of points (tuples) the array holds.
    pub fn len(&self) -> usize {
        match self {
            PointData::Scalar(v) => v.len(),
            PointData::Vector(v) => v.len(),
            PointData::Int(v) => v.len(),
        }
    }

    /// Whether the array holds no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A named point-data array.
#[derive(Debug, Clone, Copy)]
pub struct Field<'a> {
    /// The name ParaView shows (XML special characters are escaped when written).
    pub name: &'a str,
    /// The values, one per point.
    pub data: PointData<'a>,
}

/// Bytes staged before handing them to the base64 encoder (a multiple of 3 and of 8/24).
const CHUNK: usize = 3 * 8 * 512;

/// Write one inline binary array body: base64 of `[u64 byte count][bytes]`, where the
/// bytes are produced by `fill` pushing little-endian values into a staging buffer.
fn write_binary<F>(w: &mut dyn Write, byte_len: usize, fill: F) -> io::Result<()>
where
    F: FnOnce(&mut Stager<'_, '_>) -> io::Result<()>,
{
    let mut enc = EncoderWriter::new(w, &BASE64);
    enc.write_all(&(byte_len as u64).to_le_bytes())?;
    let mut stager = Stager {
        enc: &mut enc,
        buf: Vec::with_capacity(CHUNK.min(byte_len.max(8))),
        written: 0,
    };
    fill(&mut stager)?;
    stager.flush()?;
    let written = stager.written;
    debug_assert_eq!(written, byte_len);
    enc.finish()?;
    Ok(())
}

/// Collects small little-endian writes into chunks for the base64 encoder.
struct Stager<'e, 'w> {
    enc: &'e mut (dyn Write + 'w),
    buf: Vec<u8>,
    written: usize,
}

impl Stager<'_, '_> {
    fn push(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.buf.extend_from_slice(bytes);
        if self.buf.len() >= CHUNK {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> io::Result<()> {
        self.enc.write_all(&self.buf)?;
        self.written += self.buf.len();
        self.buf.clear();
        Ok(())
    }
}

/// Write a complete `<DataArray>` element with inline binary data.
fn write_data_array<F>(
    w: &mut dyn Write,
    indent: &str,
    vtk_type: &str,
    name: &str,
    num_comp: usize,
    byte_len: usize,
    fill: F,
) -> io::Result<()>
where
    F: FnOnce(&mut Stager<'_, '_>) -> io::Result<()>,
{
    write!(
        w,
        "{indent}<DataArray type=\"{vtk_type}\" Name=\"{}\" NumberOfComponents=\"{num_comp}\" format=\"binary\">\n{indent}  ",
        escape_xml(name)
    )?;
    write_binary(w, byte_len, fill)?;
    writeln!(w, "\n{indent}</DataArray>")
}

fn invalid_input(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

/// Write a particle snapshot as a VTK XML UnstructuredGrid (`.vtu`) at `path`.
///
/// Each point becomes a vertex cell; each field becomes a point-data array (see the module
/// docs for the encoding). Every field must hold exactly `points.len()` values, otherwise an
/// [`io::ErrorKind::InvalidInput`] error naming the field is returned and nothing is written.
/// The file is replaced atomically; on any error a previous file at `path` is left as it was.
pub fn write_vtu(path: &Path, points: &[DVec2], fields: &[Field]) -> io::Result<()> {
    let n = points.len();
    for f in fields {
        if f.data.len() != n {
            return Err(invalid_input(format!(
                "VTU field \"{}\" has {} values but there are {} points",
                f.name,
                f.data.len(),
                n
            )));
        }
    }
    write_atomic(path, |w| write_vtu_body(w, points, fields))
}

fn write_vtu_body(w: &mut dyn Write, points: &[DVec2], fields: &[Field]) -> io::Result<()> {
    let n = points.len();
    writeln!(w, "<?xml version=\"1.0\"?>")?;
    writeln!(
        w,
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
    )?;
    writeln!(w, "  <UnstructuredGrid>")?;
    writeln!(
        w,
        "    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">"
    )?;

    // Point data.
    writeln!(w, "      <PointData>")?;
    let ind = "        ";
    for f in fields {
        match f.data {
            PointData::Scalar(v) => write_data_array(w, ind, "Float64", f.name, 1, 8 * n, |s| {
                v.iter().try_for_each(|x| s.push(&x.to_le_bytes()))
            })?,
            PointData::Vector(v) => write_data_array(w, ind, "Float64", f.name, 3, 24 * n, |s| {
                v.iter().try_for_each(|p| push_xyz(s, *p))
            })?,
            PointData::Int(v) => write_data_array(w, ind, "Int32", f.name, 1, 4 * n, |s| {
                v.iter().try_for_each(|x| s.push(&x.to_le_bytes()))
            })?,
        }
    }
    writeln!(w, "      </PointData>")?;

    // Points.
    writeln!(w, "      <Points>")?;
    write_data_array(w, ind, "Float64", "Points", 3, 24 * n, |s| {
        points.iter().try_for_each(|p| push_xyz(s, *p))
    })?;
    writeln!(w, "      </Points>")?;

    // Cells: one vertex cell per point.
    writeln!(w, "      <Cells>")?;
    write_data_array(w, ind, "Int64", "connectivity", 1, 8 * n, |s| {
        (0..n as i64).try_for_each(|i| s.push(&i.to_le_bytes()))
    })?;
    write_data_array(w, ind, "Int64", "offsets", 1, 8 * n, |s| {
        (1..=n as i64).try_for_each(|i| s.push(&i.to_le_bytes()))
    })?;
    write_data_array(w, ind, "UInt8", "types", 1, n, |s| {
        (0..n).try_for_each(|_| s.push(&[1u8]))
    })?;
    writeln!(w, "      </Cells>")?;

    writeln!(w, "    </Piece>")?;
    writeln!(w, "  </UnstructuredGrid>")?;
    writeln!(w, "</VTKFile>")
}

fn push_xyz(s: &mut Stager<'_, '_>, p: DVec2) -> io::Result<()> {
    s.push(&p.x.to_le_bytes())?;
    s.push(&p.y.to_le_bytes())?;
    s.push(&0.0f64.to_le_bytes())
}

/// Escape the five XML special characters for use in attribute values.
fn escape_xml(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// Undo [`escape_xml`] (plus numeric character references).
fn unescape_xml(s: &str) -> io::Result<String> {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(amp) = rest.find('&') {
        out.push_str(&rest[..amp]);
        rest = &rest[amp..];
        let semi = rest
            .find(';')
            .ok_or_else(|| invalid_data(format!("unterminated XML entity in {s:?}")))?;
        let entity = &rest[1..semi];
        let c = match entity {
            "amp" => '&',
            "lt" => '<',
            "gt" => '>',
            "quot" => '"',
            "apos" => '\'',
            _ => {
                let code = if let Some(hex) = entity.strip_prefix("#x") {
                    u32::from_str_radix(hex, 16).ok()
                } else if let Some(dec) = entity.strip_prefix('#') {
                    dec.parse().ok()
                } else {
                    None
                };
                code.and_then(char::from_u32).ok_or_else(|| {
                    invalid_data(format!("unknown XML entity &{entity}; in {s:?}"))
                })?
            }
        };
        out.push(c);
        rest = &rest[semi + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

fn invalid_data(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, msg)
}

/// A ParaView collection file (`.pvd`) listing snapshots and their simulation times.
///
/// File names are stored as given and are read by ParaView relative to the directory of
/// the `.pvd` file. Every [`push`](Self::push) rewrites the whole file atomically, so the
/// file on disk is always complete and lists every snapshot pushed so far.
#[derive(Debug, Clone, PartialEq)]
pub struct PvdSeries {
    path: PathBuf,
    entries: Vec<(f64, String)>,
}

impl PvdSeries {
    /// An empty series to be written at `path`. Nothing is written until the first push.
    pub fn new(path: PathBuf) -> Self {
        PvdSeries {
            path,
            entries: Vec::new(),
        }
    }

    /// Re-read a `.pvd` file written by this module, so a resumed run can keep appending.
    ///
    /// The parser is line-oriented: each `<DataSet .../>` element must sit on one line (as
    /// this module writes them) and carry `timestep` and `file` attributes; other lines are
    /// ignored. A missing file gives the [`io::ErrorKind::NotFound`] error from reading it;
    /// malformed entries give [`io::ErrorKind::InvalidData`].
    pub fn load(path: impl AsRef<Path>) -> io::Result<Self> {
        let path = path.as_ref();
        let text = fs::read_to_string(path)?;
        let mut entries = Vec::new();
        for (lineno, line) in text.lines().enumerate() {
            let Some(start) = line.find("<DataSet") else {
                continue;
            };
            let ctx = |msg: &str| invalid_data(format!("{}:{}: {msg}", path.display(), lineno + 1));
            let attrs = parse_attributes(&line[start + "<DataSet".len()..]).map_err(|e| ctx(&e))?;
            let get = |key: &str| {
                attrs
                    .iter()
                    .find(|(k, _)| k == key)
                    .map(|(_, v)| v.as_str())
                    .ok_or_else(|| ctx(&format!("DataSet without a {key} attribute")))
            };
            let time_text = get("timestep")?;
            let time: f64 = time_text
                .trim()
                .parse()
                .map_err(|_| ctx(&format!("bad timestep {time_text:?}")))?;
            let file = unescape_xml(get("file")?).map_err(|e| ctx(&e.to_string()))?;
            entries.push((time, file));
        }
        Ok(PvdSeries {
            path: path.to_path_buf(),
            entries,
        })
    }

    /// Append a snapshot at simulation time `time`, stored in `file_name_relative` (relative
    /// to the `.pvd` file's directory), and rewrite the `.pvd` file atomically.
    ///
    /// A non-finite time is rejected with [`io::ErrorKind::InvalidInput`]. If writing fails
    /// the entry is not kept, so the in-memory list matches the file on disk.
    pub fn push(&mut self, time: f64, file_name_relative: &str) -> io::Result<()> {
        if !time.is_finite() {
            return Err(invalid_input(format!(
                "PVD timestep {time:?} for {file_name_relative:?} is not finite"
            )));
        }
        self.entries.push((time, file_name_relative.to_string()));
        let result = write_atomic(&self.path, |w| write_pvd_body(w, &self.entries));
        if result.is_err() {
            self.entries.pop();
        }
        result
    }

    /// A series at `path` holding `entries` (a resumed run's), without writing it.
    pub fn with_entries(path: PathBuf, entries: Vec<(f64, String)>) -> Self {
        PvdSeries { path, entries }
    }

    /// Write the `.pvd` file for the entries held now (atomically).
    pub fn rewrite(&self) -> io::Result<()> {
        write_atomic(&self.path, |w| write_pvd_body(w, &self.entries))
    }

    /// The snapshots listed so far, in the order they were pushed: (time, relative file name).
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// Where the `.pvd` file is written.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

fn write_pvd_body(w: &mut dyn Write, entries: &[(f64, String)]) -> io::Result<()> {
    writeln!(w, "<?xml version=\"1.0\"?>")?;
    writeln!(
        w,
        "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
    )?;
    writeln!(w, "  <Collection>")?;
    for (time, file) in entries {
        // `{:?}` is Rust's shortest round-trip form, so the time parses back exactly.
        writeln!(
            w,
            "    <DataSet timestep=\"{time:?}\" group=\"\" part=\"0\" file=\"{}\"/>",
            escape_xml(file)
        )?;
    }
    writeln!(w, "  </Collection>")?;
    writeln!(w, "</VTKFile>")
}

/// Parse `key="value"` pairs (values still escaped) up to the closing `/>` or `>`.
fn parse_attributes(mut s: &str) -> Result<Vec<(String, String)>, String> {
    let mut attrs = Vec::new();
    loop {
        s = s.trim_start();
        if s.is_empty() || s.starts_with("/>") || s.starts_with('>') {
            return Ok(attrs);
        }
        let eq = s
            .find('=')
            .ok_or_else(|| format!("attribute without a value in {s:?}"))?;
        let key = s[..eq].trim().to_string();
        let after = s[eq + 1..].trim_start();
        let quote = after
            .chars()
            .next()
            .filter(|c| *c == '"' || *c == '\'')
            .ok_or_else(|| format!("unquoted value for attribute {key}"))?;
        let body = &after[1..];
        let end = body
            .find(quote)
            .ok_or_else(|| format!("unterminated value for attribute {key}"))?;
        attrs.push((key, body[..end].to_string()));
        s = &body[end + 1..];
    }
}

/// A point-data array read back by [`read_vtu`]: its values as `f64`, `components` per
/// point (vectors keep their z component).
#[derive(Debug, Clone, PartialEq)]
pub struct ReadArray {
    pub name: String,
    pub components: usize,
    pub values: Vec<f64>,
}

/// A snapshot read back by [`read_vtu`]: the points (x, y) and the point-data arrays.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VtuData {
    pub points: Vec<DVec2>,
    pub arrays: Vec<ReadArray>,
}

impl VtuData {
    /// The point-data array called `name`, if present.
    pub fn array(&self, name: &str) -> Option<&ReadArray> {
        self.arrays.iter().find(|a| a.name == name)
    }

    /// The one-component array `name`, or an `InvalidData` error naming it.
    pub fn scalar(&self, name: &str) -> io::Result<&[f64]> {
        match self.array(name) {
            Some(a) if a.components == 1 && a.values.len() == self.points.len() => Ok(&a.values),
            Some(_) => Err(invalid_data(format!(
                "VTU array \"{name}\" is not one value per point"
            ))),
            None => Err(invalid_data(format!("VTU has no array \"{name}\""))),
        }
    }
}

/// Read a `.vtu` file written by [`write_vtu`] (inline base64 binary arrays with a
/// `UInt64` header, one `<DataArray>` element, its data and its end tag each on its own
/// line). Other VTU files are not supported: they give an `InvalidData` error, as do
/// truncated or malformed files; `Int32`, `Int64` and `UInt8` arrays are read as `f64`.
pub fn read_vtu(path: &Path) -> io::Result<VtuData> {
    let text = fs::read_to_string(path)?;
    let ctx = |lineno: usize, msg: String| {
        invalid_data(format!("{}:{}: {msg}", path.display(), lineno + 1))
    };
    let mut out = VtuData::default();
    let mut in_points = false;
    let mut lines = text.lines().enumerate();
    while let Some((lineno, line)) = lines.next() {
        let t = line.trim();
        if t.starts_with("<Points") {
            in_points = true;
        } else if t.starts_with("</Points") {
            in_points = false;
        }
        let Some(rest) = t.strip_prefix("<DataArray") else {
            continue;
        };
        let attrs = parse_attributes(rest).map_err(|e| ctx(lineno, e))?;
        let get = |k: &str| attrs.iter().find(|(a, _)| a == k).map(|(_, v)| v.as_str());
        let name = unescape_xml(get("Name").unwrap_or(""))?;
        let ty = get("type").unwrap_or("").to_string();
        let components: usize = get("NumberOfComponents")
            .unwrap_or("1")
            .parse()
            .map_err(|_| ctx(lineno, format!("bad NumberOfComponents in {name:?}")))?;
        if get("format") != Some("binary") {
            return Err(ctx(lineno, format!("array {name:?} is not inline binary")));
        }
        let (lineno, data) = lines
            .next()
            .ok_or_else(|| ctx(lineno, format!("array {name:?} has no data")))?;
        let values = decode_array(data.trim(), &ty).map_err(|e| ctx(lineno, e))?;
        if in_points {
            out.points = values
                .chunks_exact(components.max(1))
                .map(|c| DVec2::new(c[0], *c.get(1).unwrap_or(&0.0)))
                .collect();
        } else if name != "connectivity" && name != "offsets" && name != "types" {
            out.arrays.push(ReadArray {
                name,
                components,
                values,
            });
        }
    }
    let n = out.points.len();
    if let Some(a) = out
        .arrays
        .iter()
        .find(|a| a.values.len() != n * a.components)
    {
        return Err(invalid_data(format!(
            "{}: array \"{}\" does not hold {} components for each of {n} points",
            path.display(),
            a.name,
            a.components
        )));
    }
    Ok(out)
}

/// Decode one inline binary array body (base64 of `[u64 byte count][data]`) as `f64`s.
fn decode_array(b64: &str, ty: &str) -> Result<Vec<f64>, String> {
    use base64::Engine as _;
    let bytes = BASE64.decode(b64).map_err(|e| format!("bad base64: {e}"))?;
    if bytes.len() < 8 {
        return Err("array shorter than its header".into());
    }
    let len = u64::from_le_bytes(bytes[..8].try_into().expect("8 bytes")) as usize;
    let data = &bytes[8..];
    if data.len() != len {
        return Err(format!("header says {len} bytes, data has {}", data.len()));
    }
    let size = match ty {
        "Float64" | "Int64" => 8,
        "Int32" => 4,
        "UInt8" => 1,
        _ => return Err(format!("unsupported array type {ty:?}")),
    };
    if !len.is_multiple_of(size) {
        return Err(format!("{len} bytes is not a whole number of {ty}"));
    }
    Ok(data
        .chunks_exact(size)
        .map(|c| match ty {
            "Float64" => f64::from_le_bytes(c.try_into().expect("8 bytes")),
            "Int64" => i64::from_le_bytes(c.try_into().expect("8 bytes")) as f64,
            "Int32" => f64::from(i32::from_le_bytes(c.try_into().expect("4 bytes"))),
            _ => f64::from(c[0]),
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use base64::Engine as _;

    /// A fresh directory for one test.
    fn test_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("dfibsph-vtk-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// Files in `dir`, sorted.
    fn listing(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    fn sample() -> (Vec<DVec2>, Vec<f64>, Vec<DVec2>, Vec<i32>) {
        let points = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(0.1, -0.2),
            DVec2::new(1.0 / 3.0, std::f64::consts::PI),
            DVec2::new(-1.0e-300, 1.0e300),
            DVec2::new(f64::MIN_POSITIVE, -0.0),
        ];
        let rho = vec![1000.0, 999.999_999_999_9, 1.0 / 7.0, -2.5e-17, 1001.25];
        let vel = vec![
            DVec2::new(0.5, -0.5),
            DVec2::new(1.0e-12, 3.0),
            DVec2::new(-7.125, 0.1 + 0.2),
            DVec2::new(0.0, f64::EPSILON),
            DVec2::new(123456.789, -9.87654321e-5),
        ];
        let kind = vec![0, 1, -1, i32::MAX, i32::MIN];
        (points, rho, vel, kind)
    }

    fn vtkio_piece(path: &Path) -> vtkio::model::UnstructuredGridPiece {
        use vtkio::model::DataSet;
        let vtk = vtkio::Vtk::import(path).expect("vtkio reads the file");
        let DataSet::UnstructuredGrid { mut pieces, .. } = vtk.data else {
            panic!("not an UnstructuredGrid");
        };
        assert_eq!(pieces.len(), 1);
        pieces.remove(0).into_loaded_piece_data(None).unwrap()
    }

    fn point_array(
        piece: &vtkio::model::UnstructuredGridPiece,
        name: &str,
    ) -> vtkio::model::IOBuffer {
        use vtkio::model::Attribute;
        let found: Vec<_> = piece
            .data
            .point
            .iter()
            .filter_map(|a| match a {
                Attribute::DataArray(d) if d.name == name => Some(d.data.clone()),
                _ => None,
            })
            .collect();
        assert_eq!(found.len(), 1, "point array {name}");
        found.into_iter().next().unwrap()
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    fn xyz(v: &[DVec2]) -> Vec<f64> {
        v.iter().flat_map(|p| [p.x, p.y, 0.0]).collect()
    }

    #[test]
    fn vtu_round_trips_exactly_through_vtkio() {
        use vtkio::model::{CellType, IOBuffer, VertexNumbers};
        let dir = test_dir("roundtrip");
        let path = dir.join("snap.vtu");
        let (points, rho, vel, kind) = sample();
        let fields = [
            Field {
                name: "density",
                data: PointData::Scalar(&rho),
            },
            Field {
                name: "velocity",
                data: PointData::Vector(&vel),
            },
            Field {
                name: "kind",
                data: PointData::Int(&kind),
            },
        ];
        write_vtu(&path, &points, &fields).unwrap();

        let piece = vtkio_piece(&path);
        let IOBuffer::F64(pts) = &piece.points else {
            panic!("points are not Float64: {:?}", piece.points);
        };
        assert_eq!(bits(pts), bits(&xyz(&points)));

        let IOBuffer::F64(got) = point_array(&piece, "density") else {
            panic!("density is not Float64");
        };
        assert_eq!(bits(&got), bits(&rho));
        let IOBuffer::F64(got) = point_array(&piece, "velocity") else {
            panic!("velocity is not Float64");
        };
        assert_eq!(bits(&got), bits(&xyz(&vel)));
        let IOBuffer::I32(got) = point_array(&piece, "kind") else {
            panic!("kind is not Int32");
        };
        assert_eq!(got, kind);
        assert_eq!(piece.data.point.len(), 3);

        let VertexNumbers::XML {
            connectivity,
            offsets,
        } = &piece.cells.cell_verts
        else {
            panic!("cells not in XML form");
        };
        assert_eq!(connectivity, &(0..5).collect::<Vec<u64>>());
        assert_eq!(offsets, &(1..=5).collect::<Vec<u64>>());
        assert_eq!(piece.cells.types, vec![CellType::Vertex; 5]);

        // Only the finished file is left behind.
        assert_eq!(listing(&dir), vec!["snap.vtu".to_string()]);
        fs::remove_dir_all(&dir).unwrap();
    }

    /// vtkio skips the binary header without checking it, but VTK/ParaView rely on it:
    /// decode every array by hand and check header = byte count of the data.
    #[test]
    fn binary_headers_hold_the_data_byte_count() {
        let dir = test_dir("headers");
        let path = dir.join("snap.vtu");
        let (points, rho, vel, kind) = sample();
        let fields = [
            Field {
                name: "density",
                data: PointData::Scalar(&rho),
            },
            Field {
                name: "velocity",
                data: PointData::Vector(&vel),
            },
            Field {
                name: "kind",
                data: PointData::Int(&kind),
            },
        ];
        write_vtu(&path, &points, &fields).unwrap();
        let text = fs::read_to_string(&path).unwrap();
        assert!(text.contains("header_type=\"UInt64\""));
        assert!(text.contains("byte_order=\"LittleEndian\""));

        let mut seen = Vec::new();
        let mut rest = text.as_str();
        while let Some(start) = rest.find("<DataArray") {
            let tag_end = start + rest[start..].find('>').unwrap();
            let attrs = parse_attributes(&rest[start + "<DataArray".len()..tag_end]).unwrap();
            let get = |k: &str| attrs.iter().find(|(a, _)| a == k).unwrap().1.clone();
            let body_end = tag_end + rest[tag_end..].find("</DataArray>").unwrap();
            let body = rest[tag_end + 1..body_end].trim();
            let bytes = BASE64.decode(body).unwrap();
            let header = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
            let elem = match get("type").as_str() {
                "Float64" | "Int64" => 8,
                "Int32" => 4,
                "UInt8" => 1,
                t => panic!("unexpected type {t}"),
            };
            let comps: usize = get("NumberOfComponents").parse().unwrap();
            assert_eq!(get("format"), "binary");
            assert_eq!(header, bytes.len() - 8, "{}", get("Name"));
            assert_eq!(header, 5 * comps * elem, "{}", get("Name"));
            seen.push(get("Name"));
            rest = &rest[body_end..];
        }
        assert_eq!(
            seen,
            [
                "density",
                "velocity",
                "kind",
                "Points",
                "connectivity",
                "offsets",
                "types"
            ]
        );
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn mismatched_field_length_is_an_error_and_writes_nothing() {
        let dir = test_dir("mismatch");
        let path = dir.join("bad.vtu");
        let (points, rho, _, kind) = sample();
        let short = &kind[..4];
        let err = write_vtu(
            &path,
            &points,
            &[
                Field {
                    name: "density",
                    data: PointData::Scalar(&rho),
                },
                Field {
                    name: "kind",
                    data: PointData::Int(short),
                },
            ],
        )
        .unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        assert!(err.to_string().contains("\"kind\""), "{err}");
        assert!(listing(&dir).is_empty(), "{:?}", listing(&dir));

        // A longer field is rejected too, and an existing file is left untouched.
        write_vtu(&path, &points, &[]).unwrap();
        let before = fs::read(&path).unwrap();
        let long = vec![DVec2::ZERO; 6];
        let err = write_vtu(
            &path,
            &points,
            &[Field {
                name: "velocity",
                data: PointData::Vector(&long),
            }],
        )
        .unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        assert!(err.to_string().contains("velocity"), "{err}");
        assert_eq!(fs::read(&path).unwrap(), before);
        assert_eq!(listing(&dir), vec!["bad.vtu".to_string()]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn empty_point_set_is_a_valid_file() {
        let dir = test_dir("empty");
        let path = dir.join("empty.vtu");
        write_vtu(
            &path,
            &[],
            &[
                Field {
                    name: "density",
                    data: PointData::Scalar(&[]),
                },
                Field {
                    name: "velocity",
                    data: PointData::Vector(&[]),
                },
                Field {
                    name: "kind",
                    data: PointData::Int(&[]),
                },
            ],
        )
        .unwrap();
        let piece = vtkio_piece(&path);
        assert_eq!(piece.num_points(), 0);
        assert!(piece.points.is_empty());
        assert!(piece.cells.types.is_empty());
        assert_eq!(piece.data.point.len(), 3);
        for name in ["density", "velocity", "kind"] {
            assert!(point_array(&piece, name).is_empty(), "{name}");
        }
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn field_names_are_escaped() {
        let dir = test_dir("escape");
        let path = dir.join("e.vtu");
        let p = [DVec2::new(1.0, 2.0)];
        let v = [3.5];
        let name = "a<b & \"c\"";
        write_vtu(
            &path,
            &p,
            &[Field {
                name,
                data: PointData::Scalar(&v),
            }],
        )
        .unwrap();
        let piece = vtkio_piece(&path);
        let vtkio::model::IOBuffer::F64(got) = point_array(&piece, name) else {
            panic!("not Float64");
        };
        assert_eq!(got, v);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn pvd_round_trips_through_load_and_appends() {
        let dir = test_dir("pvd");
        let path = dir.join("series.pvd");
        let mut series = PvdSeries::new(path.clone());
        assert!(!path.exists(), "new() writes nothing");
        let times = [0.0, 0.1 + 0.2, 1.0e-7 / 3.0];
        let names = ["snap_000000.vtu", "vtu/snap_000001.vtu", "odd & <name>.vtu"];
        for (t, n) in times.iter().zip(names) {
            series.push(*t, n).unwrap();
        }
        assert_eq!(series.entries().len(), 3);

        let text = fs::read_to_string(&path).unwrap();
        assert!(text.contains("type=\"Collection\""), "{text}");
        assert_eq!(text.matches("<DataSet ").count(), 3);
        assert!(text.contains("timestep=\"0.30000000000000004\""), "{text}");

        let loaded = PvdSeries::load(&path).unwrap();
        assert_eq!(loaded, series);
        for ((t, n), (lt, ln)) in times.iter().zip(names).zip(loaded.entries()) {
            assert_eq!(t.to_bits(), lt.to_bits());
            assert_eq!(n, ln);
        }

        // A resumed run appends to what was loaded.
        let mut resumed = loaded;
        resumed.push(2.5, "snap_000003.vtu").unwrap();
        let again = PvdSeries::load(&path).unwrap();
        assert_eq!(again.entries().len(), 4);
        assert_eq!(again.entries()[3], (2.5, "snap_000003.vtu".to_string()));
        assert_eq!(listing(&dir), vec!["series.pvd".to_string()]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn pvd_rejects_non_finite_time_and_bad_files() {
        let dir = test_dir("pvdbad");
        let path = dir.join("s.pvd");
        let mut series = PvdSeries::new(path.clone());
        let err = series.push(f64::NAN, "a.vtu").unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        assert!(series.entries().is_empty());
        assert!(!path.exists());

        assert_eq!(
            PvdSeries::load(dir.join("missing.pvd")).unwrap_err().kind(),
            io::ErrorKind::NotFound
        );
        fs::write(&path, "<DataSet timestep=\"abc\" file=\"a.vtu\"/>\n").unwrap();
        assert_eq!(
            PvdSeries::load(&path).unwrap_err().kind(),
            io::ErrorKind::InvalidData
        );
        fs::write(&path, "<DataSet timestep=\"1.0\"/>\n").unwrap();
        assert_eq!(
            PvdSeries::load(&path).unwrap_err().kind(),
            io::ErrorKind::InvalidData
        );
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn read_vtu_round_trips_the_writer() {
        let dir = test_dir("read");
        let (points, rho, vel, kind) = sample();
        let path = dir.join("r.vtu");
        let fields = [
            Field {
                name: "density",
                data: PointData::Scalar(&rho),
            },
            Field {
                name: "velocity",
                data: PointData::Vector(&vel),
            },
            Field {
                name: "kind & <id>",
                data: PointData::Int(&kind),
            },
        ];
        write_vtu(&path, &points, &fields).unwrap();
        let back = read_vtu(&path).unwrap();
        assert_eq!(back.points.len(), points.len());
        for (a, b) in back.points.iter().zip(&points) {
            assert_eq!(a.x.to_bits(), b.x.to_bits());
            assert_eq!(a.y.to_bits(), b.y.to_bits());
        }
        let r = back.scalar("density").unwrap();
        assert!(r.iter().zip(&rho).all(|(a, b)| a.to_bits() == b.to_bits()));
        let v = back.array("velocity").unwrap();
        assert_eq!(v.components, 3);
        assert_eq!(v.values[3 * 2], vel[2].x);
        assert_eq!(v.values[3 * 2 + 1], vel[2].y);
        let k = back.scalar("kind & <id>").unwrap();
        assert_eq!(k, kind.iter().map(|&k| f64::from(k)).collect::<Vec<_>>());
        assert!(back.scalar("missing").is_err());
        assert!(back.scalar("velocity").is_err());
        // a truncated file is an error, not a panic
        let text = fs::read_to_string(&path).unwrap();
        let cut = dir.join("cut.vtu");
        fs::write(&cut, &text[..text.len() / 2]).unwrap();
        assert!(read_vtu(&cut).is_err());
        fs::remove_dir_all(&dir).unwrap();
    }
}
