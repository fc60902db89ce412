//! Minimal writer for VTK XML particle snapshots (`.vtu`) and ParaView
//! collections (`.pvd`).
//!
//! Leaf module: no other crate module and no external crate is used; the XML is
//! written by hand because vtkio 0.6.3's compressed output is unreadable and the
//! raw-appended format is short and checked with meshio (`tests/output.rs`).
//!
//! File layout of a `.vtu` written by [`write_vtu`]:
//!
//! * `<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian"
//!   header_type="UInt64">`, one `<Piece>` with `NumberOfPoints = NumberOfCells = n`;
//! * optionally `<FieldData>` before the `<Piece>`, one `DataArray` with
//!   `NumberOfTuples` per [`FieldArray`] (dataset-level values such as the
//!   stage and the load), inline `format="ascii"`: in the appended block, short
//!   arrays make meshio 5.3 mistake one array for another (it re-numbers the
//!   offsets one by one, and a new offset can equal an old one not yet read);
//! * `<PointData>` with one `DataArray` per [`PointArray`], then `<Points>`
//!   (`Float64`, 3 components, z = 0), then `<Cells>` (`connectivity` and
//!   `offsets` as `Int64`, `types` as `UInt8`, every cell a `VTK_VERTEX` = 1);
//! * every `DataArray` is `format="appended"`; the data follow in one
//!   `<AppendedData encoding="raw">` block: `_`, then for each array, in the
//!   order the arrays appear in the XML, a little-endian `u64` byte count
//!   followed by the little-endian values. The `offset` attribute of an array is
//!   the position of its byte count, counted from the byte after `_`.
//!   No compression.
//!
//! Both writers write to `<path>.tmp` first, flush and `fsync` it, then rename it
//! over `path`, so a crash never leaves a half-written snapshot under the final
//! name.

use std::ffi::OsString;
use std::fmt::Write as _;
use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// `VTK_VERTEX` cell type.
const VTK_VERTEX: u8 = 1;

/// Values of one point array, borrowed from the caller; `components` values per
/// point, point-major (`[p0c0, p0c1, .., p1c0, ..]`).
#[derive(Debug, Clone, Copy)]
pub enum ArrayData<'a> {
    /// Written as VTK `Float64`.
    F64(&'a [f64]),
    /// Written as VTK `Int32`.
    I32(&'a [i32]),
    /// Written as VTK `Int64`.
    I64(&'a [i64]),
    /// Written as VTK `UInt8`.
    U8(&'a [u8]),
}

impl ArrayData<'_> {
    /// Number of values (not points).
    pub fn len(&self) -> usize {
        match self {
            ArrayData::F64(v) => v.len(),
            ArrayData::I32(v) => v.len(),
            ArrayData::I64(v) => v.len(),
            ArrayData::U8(v) => v.len(),
        }
    }

    /// True when there are no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn vtk_type(&self) -> &'static str {
        match self {
            ArrayData::F64(_) => "Float64",
            ArrayData::I32(_) => "Int32",
            ArrayData::I64(_) => "Int64",
            ArrayData::U8(_) => "UInt8",
        }
    }

    fn byte_len(&self) -> u64 {
        let size = match self {
            ArrayData::F64(_) => 8,
            ArrayData::I32(_) => 4,
            ArrayData::I64(_) => 8,
            ArrayData::U8(_) => 1,
        };
        (self.len() as u64) * size
    }

    /// The values as ASCII text, space-separated (`{:?}` for floats: the shortest
    /// form that reads back to the same value).
    fn ascii(&self) -> String {
        let mut out = String::new();
        let mut push = |v: &dyn std::fmt::Debug| {
            if !out.is_empty() {
                out.push(' ');
            }
            let _ = write!(out, "{v:?}");
        };
        match self {
            ArrayData::F64(v) => v.iter().for_each(|x| push(x)),
            ArrayData::I32(v) => v.iter().for_each(|x| push(x)),
            ArrayData::I64(v) => v.iter().for_each(|x| push(x)),
            ArrayData::U8(v) => v.iter().for_each(|x| push(x)),
        }
        out
    }

    fn write_le<W: Write>(&self, w: &mut W) -> io::Result<()> {
        match self {
            ArrayData::F64(v) => v.iter().try_for_each(|x| w.write_all(&x.to_le_bytes())),
            ArrayData::I32(v) => v.iter().try_for_each(|x| w.write_all(&x.to_le_bytes())),
            ArrayData::I64(v) => v.iter().try_for_each(|x| w.write_all(&x.to_le_bytes())),
            ArrayData::U8(v) => w.write_all(v),
        }
    }
}

impl<'a> From<&'a [f64]> for ArrayData<'a> {
    fn from(v: &'a [f64]) -> Self {
        ArrayData::F64(v)
    }
}

impl<'a> From<&'a [i32]> for ArrayData<'a> {
    fn from(v: &'a [i32]) -> Self {
        ArrayData::I32(v)
    }
}

impl<'a> From<&'a [i64]> for ArrayData<'a> {
    fn from(v: &'a [i64]) -> Self {
        ArrayData::I64(v)
    }
}

impl<'a> From<&'a [u8]> for ArrayData<'a> {
    fn from(v: &'a [u8]) -> Self {
        ArrayData::U8(v)
    }
}

/// One named point array: `components` values per point (1 = scalar,
/// 3 = vector — see [`vec2_to_xyz`] for 2D vectors —, 6 = symmetric tensor
/// in VTK's order `(XX, YY, ZZ, XY, YZ, XZ)`, ...).
#[derive(Debug, Clone, Copy)]
pub struct PointArray<'a> {
    /// Array name as shown by ParaView / meshio; must be non-empty and unique
    /// within one file. XML special characters are escaped.
    pub name: &'a str,
    /// Values per point, at least 1. Scalars (1) are written without a
    /// `NumberOfComponents` attribute, so readers see shape `(n,)`.
    pub components: usize,
    /// The values, `components * points.len()` of them.
    pub data: ArrayData<'a>,
    /// Optional per-component names (`ComponentName0="xx"`, ...); if given, its
    /// length must equal `components`.
    pub component_names: Option<&'a [&'a str]>,
}

impl<'a> PointArray<'a> {
    /// Array without component names.
    pub fn new(name: &'a str, components: usize, data: impl Into<ArrayData<'a>>) -> Self {
        PointArray { name, components, data: data.into(), component_names: None }
    }

    /// Same array with component names (`ComponentName0`, ...).
    pub fn with_component_names(mut self, names: &'a [&'a str]) -> Self {
        self.component_names = Some(names);
        self
    }
}

/// One named field-data array: dataset-level values (one component, one tuple
/// per value), written in `<FieldData>` with `NumberOfTuples`; floats must be
/// finite (VTK's ASCII parser reads no `NaN`). Text is stored
/// as its UTF-8 bytes in a [`ArrayData::U8`] array: meshio 5.3 cannot read VTK
/// `String` arrays.
#[derive(Debug, Clone, Copy)]
pub struct FieldArray<'a> {
    /// Array name; non-empty and unique among the field arrays of one file.
    pub name: &'a str,
    /// The values, at least one.
    pub data: ArrayData<'a>,
}

impl<'a> FieldArray<'a> {
    /// Field array of the given values.
    pub fn new(name: &'a str, data: impl Into<ArrayData<'a>>) -> Self {
        FieldArray { name, data: data.into() }
    }
}

/// Flattens 2D vectors to the 3-component layout VTK expects (z = 0):
/// `[[x, y], ..]` -> `[x, y, 0, ..]`.
pub fn vec2_to_xyz(v: &[[f64; 2]]) -> Vec<f64> {
    let mut out = Vec::with_capacity(v.len() * 3);
    for &[x, y] in v {
        out.extend_from_slice(&[x, y, 0.0]);
    }
    out
}

fn invalid(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

fn validate(n_points: usize, fields: &[FieldArray], arrays: &[PointArray]) -> io::Result<()> {
    for (i, f) in fields.iter().enumerate() {
        if f.name.is_empty() {
            return Err(invalid(format!("vtu: field array #{i} has an empty name")));
        }
        if fields[..i].iter().any(|g| g.name == f.name) {
            return Err(invalid(format!("vtu: field array '{}' given twice", f.name)));
        }
        if f.data.is_empty() {
            return Err(invalid(format!("vtu: field array '{}' has no values", f.name)));
        }
        if let ArrayData::F64(v) = f.data
            && v.iter().any(|x| !x.is_finite())
        {
            return Err(invalid(format!("vtu: field array '{}' has a non-finite value", f.name)));
        }
    }
    for (i, a) in arrays.iter().enumerate() {
        if a.name.is_empty() {
            return Err(invalid(format!("vtu: point array #{i} has an empty name")));
        }
        if arrays[..i].iter().any(|b| b.name == a.name) {
            return Err(invalid(format!("vtu: point array '{}' given twice", a.name)));
        }
        if a.components == 0 {
            return Err(invalid(format!("vtu: point array '{}' has 0 components", a.name)));
        }
        let expected = a.components.checked_mul(n_points);
        if expected != Some(a.data.len()) {
            return Err(invalid(format!(
                "vtu: point array '{}' has {} values, expected {} components x {} points = {}",
                a.name,
                a.data.len(),
                a.components,
                n_points,
                expected.map_or_else(|| "overflow".to_string(), |e| e.to_string()),
            )));
        }
        if let Some(names) = a.component_names
            && names.len() != a.components
        {
            return Err(invalid(format!(
                "vtu: point array '{}' has {} component names for {} components",
                a.name,
                names.len(),
                a.components
            )));
        }
    }
    Ok(())
}

/// Escapes `s` for use inside a double-quoted XML attribute value.
fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            '\t' => out.push_str("&#9;"),
            // Other control characters are not allowed in XML 1.0 at all.
            c if (c as u32) < 0x20 => out.push('?'),
            c => out.push(c),
        }
    }
    out
}

/// `<path>.tmp` (the suffix is appended, not substituted).
fn tmp_path(path: &Path) -> PathBuf {
    let mut s: OsString = path.as_os_str().to_owned();
    s.push(".tmp");
    PathBuf::from(s)
}

/// Writes through `body` into `<path>.tmp`, syncs it and renames it to `path`.
/// On error the temporary file is removed (best effort) and `path` is untouched.
fn write_atomically(path: &Path, body: impl FnOnce(&mut BufWriter<&File>) -> io::Result<()>) -> io::Result<()> {
    let tmp = tmp_path(path);
    let result = (|| {
        let file = File::create(&tmp)?;
        let mut w = BufWriter::with_capacity(1 << 20, &file);
        body(&mut w)?;
        w.flush()?;
        drop(w);
        file.sync_all()?;
        drop(file);
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Writes an XML UnstructuredGrid `.vtu` with one `VTK_VERTEX` cell per point.
///
/// Points are written as 3D (z = 0). Every array (points, point data, cells)
/// is raw little-endian binary in one `<AppendedData encoding="raw">` block
/// with `UInt64` size headers, uncompressed. NaN and infinities are written
/// bit-exact (there is no text form of any value in the file). The write is
/// atomic (`<path>.tmp`, then rename).
///
/// # Errors
///
/// [`io::ErrorKind::InvalidInput`], before touching the file system, if an
/// array's length is not `components * points.len()` (the message names the
/// array), its name is empty or repeated, `components` is 0, or
/// `component_names` has the wrong length; otherwise any I/O error of the
/// create / write / sync / rename, after which `path` is unchanged and
/// `<path>.tmp` is removed.
pub fn write_vtu(path: &Path, points: &[[f64; 2]], arrays: &[PointArray]) -> io::Result<()> {
    write_vtu_with_fields(path, points, &[], arrays)
}

/// [`write_vtu`] with a `<FieldData>` block of dataset-level `fields` (inline
/// ASCII, floats in their shortest round-trip form); no `<FieldData>` when
/// `fields` is empty.
///
/// # Errors
///
/// As [`write_vtu`]; also [`io::ErrorKind::InvalidInput`] for a field array
/// with an empty or repeated name, no values or a non-finite value.
pub fn write_vtu_with_fields(
    path: &Path,
    points: &[[f64; 2]],
    fields: &[FieldArray],
    arrays: &[PointArray],
) -> io::Result<()> {
    let n = points.len();
    validate(n, fields, arrays)?;

    let n_u64 = n as u64;
    let mut offset: u64 = 0;
    // Returns the offset of the next block and advances past it.
    let mut next_block = |bytes: u64| {
        let o = offset;
        offset += 8 + bytes;
        o
    };

    let mut x = String::with_capacity(1024 + 256 * arrays.len());
    x.push_str("<?xml version=\"1.0\"?>\n");
    x.push_str(
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" \
         byte_order=\"LittleEndian\" header_type=\"UInt64\">\n",
    );
    x.push_str("  <UnstructuredGrid>\n");
    if !fields.is_empty() {
        x.push_str("    <FieldData>\n");
        for f in fields {
            let _ = writeln!(
                x,
                "      <DataArray type=\"{}\" Name=\"{}\" NumberOfTuples=\"{}\" format=\"ascii\">",
                f.data.vtk_type(),
                xml_escape(f.name),
                f.data.len(),
            );
            let _ = writeln!(x, "        {}", f.data.ascii());
            x.push_str("      </DataArray>\n");
        }
        x.push_str("    </FieldData>\n");
    }
    let _ = writeln!(x, "    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">");

    x.push_str("      <PointData>\n");
    for a in arrays {
        let _ = write!(x, "        <DataArray type=\"{}\" Name=\"{}\"", a.data.vtk_type(), xml_escape(a.name));
        if a.components > 1 {
            let _ = write!(x, " NumberOfComponents=\"{}\"", a.components);
        }
        if let Some(names) = a.component_names {
            for (i, cn) in names.iter().enumerate() {
                let _ = write!(x, " ComponentName{i}=\"{}\"", xml_escape(cn));
            }
        }
        let _ = writeln!(x, " format=\"appended\" offset=\"{}\"/>", next_block(a.data.byte_len()));
    }
    x.push_str("      </PointData>\n");

    x.push_str("      <Points>\n");
    let _ = writeln!(
        x,
        "        <DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" \
         format=\"appended\" offset=\"{}\"/>",
        next_block(n_u64 * 3 * 8)
    );
    x.push_str("      </Points>\n");

    x.push_str("      <Cells>\n");
    let _ = writeln!(
        x,
        "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"appended\" offset=\"{}\"/>",
        next_block(n_u64 * 8)
    );
    let _ = writeln!(
        x,
        "        <DataArray type=\"Int64\" Name=\"offsets\" format=\"appended\" offset=\"{}\"/>",
        next_block(n_u64 * 8)
    );
    let _ = writeln!(
        x,
        "        <DataArray type=\"UInt8\" Name=\"types\" format=\"appended\" offset=\"{}\"/>",
        next_block(n_u64)
    );
    x.push_str("      </Cells>\n");
    x.push_str("    </Piece>\n");
    x.push_str("  </UnstructuredGrid>\n");
    // Whitespace, then `_`, then the raw blocks. The newline after the blocks
    // matters: meshio cuts the raw section at its last '\n'.
    x.push_str("  <AppendedData encoding=\"raw\">\n   _");

    write_atomically(path, |w| {
        w.write_all(x.as_bytes())?;

        for a in arrays {
            w.write_all(&a.data.byte_len().to_le_bytes())?;
            a.data.write_le(w)?;
        }

        w.write_all(&(n_u64 * 3 * 8).to_le_bytes())?;
        for &[px, py] in points {
            w.write_all(&px.to_le_bytes())?;
            w.write_all(&py.to_le_bytes())?;
            w.write_all(&0.0f64.to_le_bytes())?;
        }

        w.write_all(&(n_u64 * 8).to_le_bytes())?;
        for i in 0..n_u64 {
            w.write_all(&(i as i64).to_le_bytes())?;
        }
        w.write_all(&(n_u64 * 8).to_le_bytes())?;
        for i in 1..=n_u64 {
            w.write_all(&(i as i64).to_le_bytes())?;
        }
        w.write_all(&n_u64.to_le_bytes())?;
        w.write_all(&vec![VTK_VERTEX; n])?;

        w.write_all(b"\n  </AppendedData>\n</VTKFile>\n")
    })
}

/// Writes a ParaView collection (`.pvd`) of snapshots: `(time, file)` pairs,
/// `file` relative to the `.pvd`'s directory (as ParaView resolves it). The
/// write is atomic (`<path>.tmp`, then rename).
///
/// # Errors
///
/// [`io::ErrorKind::InvalidInput`] for a non-finite time or an empty file name;
/// otherwise any I/O error, after which `path` is unchanged.
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> io::Result<()> {
    for (t, f) in entries {
        if !t.is_finite() {
            return Err(invalid(format!("pvd: time {t} of '{f}' is not finite")));
        }
        if f.is_empty() {
            return Err(invalid(format!("pvd: empty file name at time {t}")));
        }
    }
    let mut x = String::with_capacity(128 + 96 * entries.len());
    x.push_str("<?xml version=\"1.0\"?>\n");
    x.push_str("<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n");
    x.push_str("  <Collection>\n");
    for (t, f) in entries {
        // `{:?}` is the shortest round-trip form and switches to exponent
        // notation for very small/large values (e.g. `1e-7`).
        let _ = writeln!(x, "    <DataSet timestep=\"{t:?}\" group=\"\" part=\"0\" file=\"{}\"/>", xml_escape(f));
    }
    x.push_str("  </Collection>\n");
    x.push_str("</VTKFile>\n");
    write_atomically(path, |w| w.write_all(x.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A DataArray tag found by simple inspection of the XML header.
    #[derive(Debug)]
    struct Tag {
        name: String,
        vtk_type: String,
        components: usize,
        offset: u64,
        attrs: String,
    }

    fn attr(tag: &str, key: &str) -> Option<String> {
        let pat = format!(" {key}=\"");
        let start = tag.find(&pat)? + pat.len();
        let end = start + tag[start..].find('"')?;
        Some(tag[start..end].to_string())
    }

    /// Splits a written `.vtu` into (XML header text, raw appended bytes after
    /// `_` up to the trailing `\n  </AppendedData>`, DataArray tags in order).
    fn parse(bytes: &[u8]) -> (String, Vec<u8>, Vec<Tag>) {
        let marker = b"<AppendedData encoding=\"raw\">";
        let m = bytes.windows(marker.len()).position(|w| w == marker).expect("AppendedData");
        let head_end = m + marker.len();
        let head = std::str::from_utf8(&bytes[..head_end]).expect("utf8 header").to_string();
        let us = head_end + bytes[head_end..].iter().position(|&b| b == b'_').expect("_");
        assert!(bytes[head_end..us].iter().all(|b| b.is_ascii_whitespace()));
        let tail = b"\n  </AppendedData>\n</VTKFile>\n";
        assert!(bytes.ends_with(tail), "file must end with the closing tags");
        let raw = bytes[us + 1..bytes.len() - tail.len()].to_vec();

        let mut tags = Vec::new();
        // the inline field data come first; the appended arrays follow them
        let appended = head.rsplit("</FieldData>").next().expect("header");
        for piece in appended.split("<DataArray ").skip(1) {
            let t = &piece[..piece.find("/>").expect("self-closing DataArray")];
            let t = format!(" {t}");
            assert_eq!(attr(&t, "format").as_deref(), Some("appended"));
            tags.push(Tag {
                name: attr(&t, "Name").expect("Name"),
                vtk_type: attr(&t, "type").expect("type"),
                components: attr(&t, "NumberOfComponents").map_or(1, |c| c.parse().unwrap()),
                offset: attr(&t, "offset").expect("offset").parse().expect("offset int"),
                attrs: t,
            });
        }
        (head, raw, tags)
    }

    /// Walks the appended blocks: checks each is an 8-byte length + bytes,
    /// offsets equal the running position (so are monotone) and the blocks
    /// exactly fill the appended section. Returns each block's payload.
    fn blocks<'r>(raw: &'r [u8], tags: &[Tag]) -> Vec<&'r [u8]> {
        let mut pos = 0usize;
        let mut out = Vec::new();
        for t in tags {
            assert_eq!(t.offset as usize, pos, "offset of '{}'", t.name);
            let len = u64::from_le_bytes(raw[pos..pos + 8].try_into().unwrap()) as usize;
            out.push(&raw[pos + 8..pos + 8 + len]);
            pos += 8 + len;
        }
        assert_eq!(pos, raw.len(), "appended section byte count");
        out
    }

    fn f64s(b: &[u8]) -> Vec<f64> {
        b.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect()
    }
    fn i64s(b: &[u8]) -> Vec<i64> {
        b.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect()
    }
    fn i32s(b: &[u8]) -> Vec<i32> {
        b.chunks_exact(4).map(|c| i32::from_le_bytes(c.try_into().unwrap())).collect()
    }

    fn tmpdir() -> tempfile::TempDir {
        tempfile::tempdir().unwrap()
    }

    fn no_tmp_left(dir: &Path) {
        for e in fs::read_dir(dir).unwrap() {
            let name = e.unwrap().file_name();
            assert!(!name.to_string_lossy().ends_with(".tmp"), "left over {name:?}");
        }
    }

    #[test]
    fn layout_offsets_and_values_round_trip() {
        let dir = tmpdir();
        let path = dir.path().join("snap.vtu");
        let pts = [[0.0, 1.0], [2.5, -3.0], [f64::NAN, 4.0]];
        let vel = vec2_to_xyz(&[[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]);
        let rho = [1000.0, f64::NAN, f64::INFINITY];
        let stress: Vec<f64> = (0..18).map(|i| i as f64 * 0.5).collect();
        let group = [7i32, -1, i32::MAX];
        let flag = [0u8, 1, 255];
        let cn: &[&str] = &["XX", "YY", "ZZ", "XY", "YZ", "XZ"];
        let arrays = [
            PointArray::new("velocity", 3, &vel[..]),
            PointArray::new("density", 1, &rho[..]),
            PointArray::new("stress", 6, &stress[..]).with_component_names(cn),
            PointArray::new("group", 1, &group[..]),
            PointArray::new("flag", 1, &flag[..]),
        ];
        write_vtu(&path, &pts, &arrays).unwrap();
        no_tmp_left(dir.path());

        let bytes = fs::read(&path).unwrap();
        let (head, raw, tags) = parse(&bytes);
        assert!(head.starts_with("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\""));
        assert!(head.contains("header_type=\"UInt64\""));
        assert!(head.contains("byte_order=\"LittleEndian\""));
        assert!(head.contains("<Piece NumberOfPoints=\"3\" NumberOfCells=\"3\">"));
        assert!(!head.contains("compressor"));

        let names: Vec<_> = tags.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(
            names,
            ["velocity", "density", "stress", "group", "flag", "Points", "connectivity", "offsets", "types"]
        );
        let types: Vec<_> = tags.iter().map(|t| t.vtk_type.as_str()).collect();
        assert_eq!(types, ["Float64", "Float64", "Float64", "Int32", "UInt8", "Float64", "Int64", "Int64", "UInt8"]);
        let comps: Vec<_> = tags.iter().map(|t| t.components).collect();
        assert_eq!(comps, [3, 1, 6, 1, 1, 3, 1, 1, 1]);
        // Scalars carry no NumberOfComponents attribute.
        assert!(!tags[1].attrs.contains("NumberOfComponents"));
        assert!(tags[2].attrs.contains(
            "ComponentName0=\"XX\" ComponentName1=\"YY\" ComponentName2=\"ZZ\" \
             ComponentName3=\"XY\" ComponentName4=\"YZ\" ComponentName5=\"XZ\""
        ));
        assert!(!head.contains("<FieldData>"));
        assert!(!tags[0].attrs.contains("ComponentName"));
        assert!(tags.windows(2).all(|w| w[0].offset < w[1].offset), "offsets monotone");

        // Byte count of the appended section: 9 headers + payloads.
        let n = 3;
        let expected = 9 * 8 + (n * 3 * 8) + n * 8 + n * 6 * 8 + n * 4 + n + (n * 3 * 8) + n * 8 + n * 8 + n;
        assert_eq!(raw.len(), expected);

        let b = blocks(&raw, &tags);
        assert_eq!(f64s(b[0]), vel);
        let d = f64s(b[1]);
        assert_eq!(d[0], 1000.0);
        assert!(d[1].is_nan());
        assert_eq!(d[2], f64::INFINITY);
        assert_eq!(f64s(b[2]), stress);
        assert_eq!(i32s(b[3]), group);
        assert_eq!(b[4], flag);
        let p = f64s(b[5]);
        assert_eq!(p.len(), 9);
        assert_eq!(&p[..2], &[0.0, 1.0]);
        assert_eq!(&p[3..5], &[2.5, -3.0]);
        assert!(p[6].is_nan() && p[7] == 4.0);
        assert_eq!([p[2], p[5], p[8]], [0.0; 3]);
        assert_eq!(i64s(b[6]), [0, 1, 2]);
        assert_eq!(i64s(b[7]), [1, 2, 3]);
        assert_eq!(b[8], [VTK_VERTEX; 3]);
    }

    #[test]
    fn field_data_comes_first_with_tuples() {
        let dir = tmpdir();
        let path = dir.path().join("fields.vtu");
        let stage = [2i32];
        let name = b"lining";
        let step = [i64::MAX];
        let load = [0.5, 1.25];
        let fields = [
            FieldArray::new("stage_index", &stage[..]),
            FieldArray::new("stage_name", &name[..]),
            FieldArray::new("step", &step[..]),
            FieldArray::new("load", &load[..]),
        ];
        let v = [7.0];
        write_vtu_with_fields(&path, &[[1.0, 2.0]], &fields, &[PointArray::new("a", 1, &v[..])]).unwrap();
        let bytes = fs::read(&path).unwrap();
        let head = std::str::from_utf8(&bytes[..bytes.windows(5).position(|w| w == b"<Piec").unwrap()]).unwrap();
        assert!(head.contains(
            "    <FieldData>\n      <DataArray type=\"Int32\" Name=\"stage_index\" NumberOfTuples=\"1\" \
             format=\"ascii\">\n        2\n      </DataArray>\n"
        ));
        assert!(
            head.contains(
                "Name=\"stage_name\" NumberOfTuples=\"6\" format=\"ascii\">\n        108 105 110 105 110 103\n"
            )
        );
        assert!(head.contains(
            "type=\"Int64\" Name=\"step\" NumberOfTuples=\"1\" format=\"ascii\">\n        9223372036854775807\n"
        ));
        assert!(
            head.contains("type=\"Float64\" Name=\"load\" NumberOfTuples=\"2\" format=\"ascii\">\n        0.5 1.25\n")
        );
        assert!(head.ends_with("    </FieldData>\n    "));
        // the appended data hold the point data only
        let (_, raw, tags) = parse(&bytes);
        assert_eq!(tags[0].name, "a");
        assert_eq!(f64s(blocks(&raw, &tags)[0]), v);

        let e: &[u8] = &[];
        for bad in [
            vec![FieldArray::new("", &stage[..])],
            vec![FieldArray::new("x", &stage[..]), FieldArray::new("x", &load[..])],
            vec![FieldArray::new("empty", e)],
            vec![FieldArray::new("nan", &[f64::NAN][..])],
        ] {
            let err = write_vtu_with_fields(&path, &[[0.0; 2]], &bad, &[]).unwrap_err();
            assert_eq!(err.kind(), io::ErrorKind::InvalidInput, "{err}");
        }
    }

    #[test]
    fn nan_payload_is_bit_exact() {
        let dir = tmpdir();
        let path = dir.path().join("nan.vtu");
        let odd_nan = f64::from_bits(0x7ff8_dead_beef_0001);
        let vals = [odd_nan, -f64::NAN, f64::NEG_INFINITY, -0.0];
        write_vtu(&path, &[[0.0; 2]; 4], &[PointArray::new("v", 1, &vals[..])]).unwrap();
        let bytes = fs::read(&path).unwrap();
        let (_, raw, tags) = parse(&bytes);
        let got = f64s(blocks(&raw, &tags)[0]);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&got), bits(&vals));
    }

    #[test]
    fn zero_points_and_no_arrays() {
        let dir = tmpdir();
        let path = dir.path().join("empty.vtu");
        write_vtu(&path, &[], &[]).unwrap();
        let bytes = fs::read(&path).unwrap();
        let (head, raw, tags) = parse(&bytes);
        assert!(head.contains("NumberOfPoints=\"0\" NumberOfCells=\"0\""));
        assert_eq!(tags.len(), 4);
        assert!(blocks(&raw, &tags).iter().all(|b| b.is_empty()));
        assert_eq!(raw.len(), 4 * 8);
    }

    #[test]
    fn wrong_length_is_invalid_input_and_writes_nothing() {
        let dir = tmpdir();
        let path = dir.path().join("bad.vtu");
        let v = [1.0; 5];
        let err = write_vtu(&path, &[[0.0; 2]; 2], &[PointArray::new("velocity", 3, &v[..])]).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        assert!(err.to_string().contains("'velocity'"), "{err}");
        assert!(!path.exists());
        no_tmp_left(dir.path());

        // An existing file is left untouched by a rejected write.
        fs::write(&path, b"old").unwrap();
        let g = [1i32; 3];
        let err = write_vtu(&path, &[[0.0; 2]; 2], &[PointArray::new("group", 1, &g[..])]).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        assert!(err.to_string().contains("'group'"), "{err}");
        assert_eq!(fs::read(&path).unwrap(), b"old");
    }

    #[test]
    fn other_invalid_inputs() {
        let dir = tmpdir();
        let path = dir.path().join("bad.vtu");
        let pts = [[0.0; 2]; 2];
        let v = [0.0; 2];
        let s = [0.0; 8];
        let cases: Vec<Vec<PointArray>> = vec![
            vec![PointArray::new("", 1, &v[..])],
            vec![PointArray::new("a", 1, &v[..]), PointArray::new("a", 1, &v[..])],
            vec![PointArray::new("zero", 0, &v[..])],
            vec![PointArray::new("stress", 4, &s[..]).with_component_names(&["xx", "yy"])],
        ];
        for arrays in cases {
            let err = write_vtu(&path, &pts, &arrays).unwrap_err();
            assert_eq!(err.kind(), io::ErrorKind::InvalidInput, "{err}");
        }
        assert!(!path.exists());
    }

    #[test]
    fn atomic_overwrite_leaves_no_tmp() {
        let dir = tmpdir();
        let path = dir.path().join("snap.vtu");
        fs::write(&path, b"previous").unwrap();
        let v = [1.0, 2.0];
        write_vtu(&path, &[[0.0; 2]; 2], &[PointArray::new("a", 1, &v[..])]).unwrap();
        assert!(fs::read(&path).unwrap().starts_with(b"<?xml"));
        assert_eq!(tmp_path(&path), dir.path().join("snap.vtu.tmp"));
        no_tmp_left(dir.path());

        // A failing write (directory does not exist) leaves nothing behind.
        let missing = dir.path().join("nope").join("x.vtu");
        assert!(write_vtu(&missing, &[], &[]).is_err());
        assert!(write_pvd(&missing, &[]).is_err());
        no_tmp_left(dir.path());
    }

    #[test]
    fn names_are_xml_escaped() {
        let dir = tmpdir();
        let path = dir.path().join("esc.vtu");
        let v = [0.0; 2];
        let cn: &[&str] = &["a<b", "c\"d"];
        write_vtu(&path, &[[0.0; 2]], &[PointArray::new("p&q \"r\"", 2, &v[..]).with_component_names(cn)]).unwrap();
        let bytes = fs::read(&path).unwrap();
        let (head, _, _) = parse(&bytes);
        assert!(head.contains("Name=\"p&amp;q &quot;r&quot;\""));
        assert!(head.contains("ComponentName0=\"a&lt;b\" ComponentName1=\"c&quot;d\""));
    }

    #[test]
    fn pvd_contents() {
        let dir = tmpdir();
        let path = dir.path().join("run.pvd");
        let entries =
            vec![(0.0, "snap_0000.vtu".to_string()), (0.1, "snap_0001.vtu".to_string()), (1e-7, "a&b.vtu".to_string())];
        write_pvd(&path, &entries).unwrap();
        no_tmp_left(dir.path());
        let s = fs::read_to_string(&path).unwrap();
        assert!(s.starts_with("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\""));
        assert!(s.contains("<DataSet timestep=\"0.0\" group=\"\" part=\"0\" file=\"snap_0000.vtu\"/>"));
        assert!(s.contains("timestep=\"0.1\" group=\"\" part=\"0\" file=\"snap_0001.vtu\"/>"));
        assert!(s.contains("timestep=\"1e-7\" group=\"\" part=\"0\" file=\"a&amp;b.vtu\"/>"));
        assert!(s.ends_with("  </Collection>\n</VTKFile>\n"));
        assert_eq!(s.matches("<DataSet ").count(), 3);

        let err = write_pvd(&path, &[(f64::NAN, "x.vtu".into())]).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        let err = write_pvd(&path, &[(1.0, String::new())]).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        // The rejected writes kept the earlier file.
        assert_eq!(fs::read_to_string(&path).unwrap(), s);
    }
}
