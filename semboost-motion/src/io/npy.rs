//! `.npy` reading and writing for motion arrays (docs/design.md §Motion conventions: float32, C order).
//!
//! Reading accepts float32 and float64 (either byte order) in C order and always yields `f32`;
//! writing produces little-endian float32 (or float64 on request) atomically. Every error names the
//! file and the problem: truncated or corrupt data, an unknown dtype, Fortran order, a wrong
//! shape or a non-finite value. The [format](https://numpy.org/doc/stable/reference/generated/numpy.lib.format.html)
//! header is parsed by [`npyz`].

use std::fmt;
use std::path::{Path, PathBuf};

use npyz::{TypeChar, WriterBuilder};

use crate::io::atomic::atomic_write;
use crate::limits::MAX_FILE_BYTES;

/// What went wrong with one `.npy` file (see [`NpyError`] for the file).
#[derive(Debug, thiserror::Error)]
pub enum NpyProblem {
    #[error("cannot read or write the file: {0}")]
    Io(std::io::Error),
    #[error("not a valid .npy file (corrupt header): {0}")]
    CorruptHeader(String),
    #[error(
        "file of {bytes} bytes is larger than the {max} bytes accepted (limits::MAX_FILE_BYTES)"
    )]
    TooLarge { bytes: u64, max: u64 },
    #[error(
        "truncated data: the header promises {expected} bytes of data, the file holds {found}"
    )]
    Truncated { expected: usize, found: usize },
    #[error(
        "corrupt data: {extra} unexpected bytes after the {expected} bytes the header promises"
    )]
    TrailingBytes { expected: usize, extra: usize },
    #[error("unsupported dtype {0} (expected float32 '<f4' or float64 '<f8')")]
    UnsupportedDtype(String),
    #[error("Fortran-order arrays are not supported (save with C order)")]
    FortranOrder,
    #[error("not a motion: {0}")]
    NotAMotion(String),
    #[error("wrong shape {found:?}, expected {expected}")]
    WrongShape { expected: String, found: Vec<usize> },
    #[error("non-finite value {value} at index {index:?}")]
    NonFinite { index: Vec<usize>, value: f64 },
    #[error("value {value} at index {index:?} is out of range: expected {expected}")]
    OutOfRange {
        index: Vec<usize>,
        value: f32,
        expected: String,
    },
    #[error("data length {len} does not match shape {shape:?}")]
    LengthMismatch { len: usize, shape: Vec<usize> },
}

/// An error reading or writing the `.npy` file `path`.
#[derive(Debug)]
pub struct NpyError {
    /// The file (or, for in-memory data, the name the caller gave it).
    pub path: PathBuf,
    pub problem: NpyProblem,
}

impl fmt::Display for NpyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.problem)
    }
}

// The message already contains the problem, so it is not repeated as a `source`.
impl std::error::Error for NpyError {}

impl From<std::io::Error> for NpyProblem {
    fn from(e: std::io::Error) -> Self {
        NpyProblem::Io(e)
    }
}

impl NpyError {
    pub fn new(path: impl Into<PathBuf>, problem: NpyProblem) -> Self {
        Self {
            path: path.into(),
            problem,
        }
    }
}

/// A dense C-order array of `f32` with its shape.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NpyArray {
    pub shape: Vec<usize>,
    pub data: Vec<f32>,
}

impl NpyArray {
    /// Number of elements (product of the shape).
    pub fn len(&self) -> usize {
        self.data.len()
    }

    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }
}

/// Reads a float32 or float64 C-order `.npy` file as `f32`, rejecting NaN/Inf.
pub fn read_array(path: &Path) -> Result<NpyArray, NpyError> {
    check_file_size(path)?;
    let bytes = std::fs::read(path).map_err(|e| NpyError::new(path, e.into()))?;
    parse_array(&bytes).map_err(|p| NpyError::new(path, p))
}

/// [`read_array`] keeping NaN (±Inf still refused): for arrays whose NaN means "free", the
/// control targets of `generate --trajectory / --control` (issue #40).
pub fn read_array_with_nan(path: &Path) -> Result<NpyArray, NpyError> {
    check_file_size(path)?;
    let bytes = std::fs::read(path).map_err(|e| NpyError::new(path, e.into()))?;
    let mut array = NpyArray::default();
    parse_array_into(&bytes, &mut array, Values::FiniteOrNan)
        .map_err(|p| NpyError::new(path, p))?;
    Ok(array)
}

/// [`write_f32`] keeping NaN (±Inf still refused), the writer of [`read_array_with_nan`]'s files.
pub fn write_f32_with_nan(path: &Path, shape: &[usize], data: &[f32]) -> Result<(), NpyError> {
    let err = |p| NpyError::new(path, p);
    check_len(data.len(), shape).map_err(err)?;
    check_values(data, shape, Values::FiniteOrNan).map_err(err)?;
    write_typed(path, shape, data.iter().copied()).map_err(err)
}

/// Which values an array may hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Values {
    Finite,
    FiniteOrNan,
}

/// Like [`read_array`], for the bytes of a `.npy` file already in memory; `name` labels errors.
pub fn read_array_from_bytes(bytes: &[u8], name: &str) -> Result<NpyArray, NpyError> {
    parse_array(bytes).map_err(|p| NpyError::new(name, p))
}

/// Reads many `.npy` files through one reusable buffer: after the first few files, a read costs
/// no allocation (for directory checks over thousands of clips).
#[derive(Debug, Default)]
pub struct NpyReader {
    /// File bytes; only the first `filled` of them (see [`NpyReader::read_into`]) are current.
    bytes: Vec<u8>,
}

/// Growth step of [`NpyReader`]'s buffer.
const READ_CHUNK: usize = 64 * 1024;

impl NpyReader {
    /// [`read_array`] into `out` (its buffers are reused; on error its contents are
    /// unspecified).
    pub fn read_into(&mut self, path: &Path, out: &mut NpyArray) -> Result<(), NpyError> {
        check_file_size(path)?;
        let filled = self
            .fill_from(path)
            .map_err(|e| NpyError::new(path, e.into()))?;
        parse_array_into(&self.bytes[..filled], out, Values::Finite)
            .map_err(|p| NpyError::new(path, p))
    }

    /// Reads the whole file into the buffer (which only grows, so it is zeroed only once);
    /// returns the file's length.
    fn fill_from(&mut self, path: &Path) -> std::io::Result<usize> {
        use std::io::Read;
        let mut file = std::fs::File::open(path)?;
        let mut filled = 0;
        loop {
            if filled == self.bytes.len() {
                self.bytes.resize(filled + READ_CHUNK, 0);
            }
            match file.read(&mut self.bytes[filled..]) {
                Ok(0) => return Ok(filled),
                Ok(n) => filled += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
    }
}

/// Reads only the header: the shape of the array in `path` (for cheap directory checks).
pub fn read_shape(path: &Path) -> Result<Vec<usize>, NpyError> {
    use std::io::Read;
    let err = |p| NpyError::new(path, p);
    let file = std::fs::File::open(path).map_err(|e| err(e.into()))?;
    let file_len = file.metadata().map_err(|e| err(e.into()))?.len();
    let mut reader = std::io::BufReader::new(file);
    let mut head = Vec::with_capacity(PRE_HEADER_BYTES);
    (&mut reader)
        .take(PRE_HEADER_BYTES as u64)
        .read_to_end(&mut head)
        .map_err(|e| err(e.into()))?;
    // The declared header length is checked against the file before it is read.
    check_header(&head, file_len).map_err(err)?;
    if let Some((declared, start)) = pre_header(&head) {
        let wanted = (start as u64 + declared).saturating_sub(head.len() as u64);
        (&mut reader)
            .take(wanted)
            .read_to_end(&mut head)
            .map_err(|e| err(e.into()))?;
        check_header(&head, file_len).map_err(err)?;
    }
    let header = npyz::NpyHeader::from_reader(head.as_slice().chain(reader))
        .map_err(|e| err(header_problem(e)))?;
    Ok(header.shape().iter().map(|&d| d as usize).collect())
}

/// Refuses a file over [`MAX_FILE_BYTES`] before it is read into memory.
fn check_file_size(path: &Path) -> Result<(), NpyError> {
    let bytes = std::fs::metadata(path)
        .map_err(|e| NpyError::new(path, e.into()))?
        .len();
    if bytes > MAX_FILE_BYTES {
        return Err(NpyError::new(
            path,
            NpyProblem::TooLarge {
                bytes,
                max: MAX_FILE_BYTES,
            },
        ));
    }
    Ok(())
}

/// Magic, version and header length of format version 2 and 3 (version 1's are 10 bytes).
const PRE_HEADER_BYTES: usize = 12;

/// Deepest bracket nesting accepted in a header: numpy's own headers nest at most a few deep
/// (structured dtypes), and npyz's parser (`py_literal`) backtracks exponentially in the depth:
/// fuzzing found a 267-byte header with 20 nested `{` that parsed for minutes (issue #18).
const MAX_HEADER_NESTING: usize = 8;

/// The header length a `.npy` declares and where the header starts, from its first bytes;
/// `None` when they are no `.npy` pre-header (npyz then gives its own error).
fn pre_header(bytes: &[u8]) -> Option<(u64, usize)> {
    if bytes.get(..6)? != b"\x93NUMPY" {
        return None;
    }
    match bytes.get(6)? {
        1 => Some((
            u64::from(u16::from_le_bytes(bytes.get(8..10)?.try_into().ok()?)),
            10,
        )),
        2 | 3 => Some((
            u64::from(u32::from_le_bytes(bytes.get(8..12)?.try_into().ok()?)),
            12,
        )),
        _ => None,
    }
}

/// Checks what npyz would trust in the first bytes of a `.npy` of `file_len` bytes: the declared
/// header length (npyz allocates it before reading: up to 4 GiB in versions 2 and 3, so a
/// 12-byte file could ask for 4 GiB) and, when the header is among `bytes`, its nesting.
fn check_header(bytes: &[u8], file_len: u64) -> Result<(), NpyProblem> {
    let Some((declared, start)) = pre_header(bytes) else {
        return Ok(());
    };
    let available = file_len.saturating_sub(start as u64);
    if declared > available {
        return Err(NpyProblem::CorruptHeader(format!(
            "the header declares {declared} bytes but the file has {available} after the preamble"
        )));
    }
    if let Some(text) = bytes.get(start..start + declared as usize) {
        let mut depth = 0usize;
        for &b in text {
            match b {
                b'(' | b'[' | b'{' => depth += 1,
                b')' | b']' | b'}' => depth = depth.saturating_sub(1),
                _ => {}
            }
            if depth > MAX_HEADER_NESTING {
                return Err(NpyProblem::CorruptHeader(format!(
                    "brackets nested more than {MAX_HEADER_NESTING} deep (a numpy header nests a few)"
                )));
            }
        }
    }
    Ok(())
}

fn header_problem(e: std::io::Error) -> NpyProblem {
    NpyProblem::CorruptHeader(e.to_string())
}

/// A float dtype: item size and byte order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct FloatType {
    size: usize,
    big_endian: bool,
}

/// The parts of a header this module needs.
#[derive(Debug, Clone, PartialEq)]
struct Header {
    dtype: FloatType,
    shape: Vec<usize>,
    data_offset: usize,
}

fn parse_array(bytes: &[u8]) -> Result<NpyArray, NpyProblem> {
    let mut array = NpyArray::default();
    parse_array_into(bytes, &mut array, Values::Finite)?;
    Ok(array)
}

/// [`parse_array`] into `out`, reusing its buffers.
fn parse_array_into(bytes: &[u8], out: &mut NpyArray, values: Values) -> Result<(), NpyProblem> {
    // numpy's own headers are parsed directly; anything unusual goes through npyz, which
    // also gives the precise error for malformed headers and unsupported dtypes.
    let header = match fast_header(bytes) {
        Some(h) => h,
        None => npyz_header(bytes)?,
    };
    let Header {
        dtype,
        shape,
        data_offset,
    } = header;
    let rest = &bytes[data_offset..];
    let expected = shape
        .iter()
        .try_fold(dtype.size, |acc, &d| acc.checked_mul(d))
        .ok_or_else(|| NpyProblem::CorruptHeader(format!("shape {shape:?} is too large")))?;
    if rest.len() < expected {
        return Err(NpyProblem::Truncated {
            expected,
            found: rest.len(),
        });
    }
    if rest.len() > expected {
        return Err(NpyProblem::TrailingBytes {
            expected,
            extra: rest.len() - expected,
        });
    }
    decode_into(rest, dtype, &shape, &mut out.data, values)?;
    check_values(&out.data, &shape, values)?;
    out.shape = shape;
    Ok(())
}

/// Bulk conversion of the data bytes into `out` (vectorises; no per-element reader).
fn decode_into(
    raw: &[u8],
    dtype: FloatType,
    shape: &[usize],
    out: &mut Vec<f32>,
    values: Values,
) -> Result<(), NpyProblem> {
    out.clear();
    match (dtype.size, dtype.big_endian) {
        (4, false) => out.extend(
            raw.as_chunks::<4>()
                .0
                .iter()
                .map(|&c| f32::from_le_bytes(c)),
        ),
        (4, true) => out.extend(
            raw.as_chunks::<4>()
                .0
                .iter()
                .map(|&c| f32::from_be_bytes(c)),
        ),
        _ => {
            let wide: Vec<f64> = raw
                .as_chunks::<8>()
                .0
                .iter()
                .map(|&b| {
                    if dtype.big_endian {
                        f64::from_be_bytes(b)
                    } else {
                        f64::from_le_bytes(b)
                    }
                })
                .collect();
            check_finite_f64(&wide, shape, values)?;
            out.extend(wide.into_iter().map(|v| v as f32));
        }
    }
    Ok(())
}

/// Header through npyz (general, with npyz's error messages).
fn npyz_header(bytes: &[u8]) -> Result<Header, NpyProblem> {
    check_header(bytes, bytes.len() as u64)?;
    let mut rest = bytes;
    let header = npyz::NpyHeader::from_reader(&mut rest).map_err(header_problem)?;
    if header.order() == npyz::Order::Fortran {
        return Err(NpyProblem::FortranOrder);
    }
    let dtype = float_type(&header.dtype())?;
    let shape = header.shape().iter().map(|&d| d as usize).collect();
    Ok(Header {
        dtype,
        shape,
        data_offset: bytes.len() - rest.len(),
    })
}

/// The header exactly as `numpy.save` writes it (version 1–3, keys in any order, C order,
/// `<f4`/`>f4`/`<f8`/`>f8`); `None` for anything else.
fn fast_header(bytes: &[u8]) -> Option<Header> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return None;
    }
    let (len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 => (
            u32::from_le_bytes(bytes.get(8..12)?.try_into().ok()?) as usize,
            12,
        ),
        _ => return None,
    };
    let text = std::str::from_utf8(bytes.get(start..start + len)?).ok()?;
    let body = text.trim().strip_prefix('{')?.strip_suffix('}')?;
    let (mut dtype, mut fortran, mut shape) = (None, None, None);
    let mut rest = body.trim();
    while !rest.is_empty() {
        let (key, after) = rest.split_once(':')?;
        let key = key.trim().trim_matches(|c| c == '\'' || c == '"');
        let after = after.trim_start();
        let (value, next) = if after.starts_with('(') {
            let end = after.find(')')?;
            (&after[..=end], &after[end + 1..])
        } else {
            after.split_once(',').unwrap_or((after, ""))
        };
        match key {
            "descr" => {
                dtype = Some(match value.trim().trim_matches(|c| c == '\'' || c == '"') {
                    "<f4" => FloatType {
                        size: 4,
                        big_endian: false,
                    },
                    ">f4" => FloatType {
                        size: 4,
                        big_endian: true,
                    },
                    "<f8" => FloatType {
                        size: 8,
                        big_endian: false,
                    },
                    ">f8" => FloatType {
                        size: 8,
                        big_endian: true,
                    },
                    _ => return None,
                })
            }
            "fortran_order" => fortran = Some(value.trim()),
            "shape" => {
                let inner = value.trim().strip_prefix('(')?.strip_suffix(')')?;
                let dims: Option<Vec<usize>> = inner
                    .split(',')
                    .map(str::trim)
                    .filter(|d| !d.is_empty())
                    .map(|d| d.parse().ok())
                    .collect();
                shape = Some(dims?);
            }
            _ => return None,
        }
        rest = next.trim_start().trim_start_matches(',').trim_start();
    }
    if fortran? != "False" {
        return None;
    }
    Some(Header {
        dtype: dtype?,
        shape: shape?,
        data_offset: start + len,
    })
}

/// 4- or 8-byte float dtypes; anything else is an unsupported dtype.
fn float_type(dtype: &npyz::DType) -> Result<FloatType, NpyProblem> {
    match dtype {
        npyz::DType::Plain(ts) if ts.type_char() == TypeChar::Float => match ts.size_field() {
            4 | 8 => Ok(FloatType {
                size: ts.size_field() as usize,
                big_endian: ts.endianness() == npyz::Endianness::Big,
            }),
            _ => Err(NpyProblem::UnsupportedDtype(ts.to_string())),
        },
        other => Err(NpyProblem::UnsupportedDtype(other.descr())),
    }
}

pub(crate) fn unravel(mut flat: usize, shape: &[usize]) -> Vec<usize> {
    let mut index = vec![0; shape.len()];
    for (slot, &d) in index.iter_mut().zip(shape).rev() {
        if d > 0 {
            *slot = flat % d;
            flat /= d;
        }
    }
    index
}

/// [`check_finite`], letting NaN through for [`Values::FiniteOrNan`].
fn check_values(data: &[f32], shape: &[usize], values: Values) -> Result<(), NpyProblem> {
    if values == Values::Finite {
        return check_finite(data, shape);
    }
    match data.iter().position(|v| v.is_infinite()) {
        None => Ok(()),
        Some(i) => Err(NpyProblem::NonFinite {
            index: unravel(i, shape),
            value: data[i] as f64,
        }),
    }
}

fn check_finite(data: &[f32], shape: &[usize]) -> Result<(), NpyProblem> {
    // Branch-free pass on the bit patterns first (vectorises); locate the value only when
    // there is one. An all-ones exponent (Inf, NaN) plus one exponent step carries into the
    // cleared sign bit.
    const EXPONENT: u32 = 0x7f80_0000;
    const EXPONENT_STEP: u32 = 0x0080_0000;
    let carry = data.iter().fold(0u32, |acc, v| {
        acc | ((v.to_bits() & EXPONENT) + EXPONENT_STEP)
    });
    if carry & 0x8000_0000 == 0 {
        return Ok(());
    }
    match data.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(NpyProblem::NonFinite {
            index: unravel(i, shape),
            value: data[i] as f64,
        }),
    }
}

fn check_finite_f64(data: &[f64], shape: &[usize], values: Values) -> Result<(), NpyProblem> {
    // Finite float64 values beyond f32's range would become ±inf; reject them as non-finite too.
    let nan_ok = values == Values::FiniteOrNan;
    match data
        .iter()
        .position(|v| !((v.is_finite() && v.abs() <= f32::MAX as f64) || (nan_ok && v.is_nan())))
    {
        None => Ok(()),
        Some(i) => Err(NpyProblem::NonFinite {
            index: unravel(i, shape),
            value: data[i],
        }),
    }
}

fn check_len(len: usize, shape: &[usize]) -> Result<(), NpyProblem> {
    if shape.iter().product::<usize>() != len {
        return Err(NpyProblem::LengthMismatch {
            len,
            shape: shape.to_vec(),
        });
    }
    Ok(())
}

/// Writes `data` (C order, `shape`) as little-endian float32, atomically. NaN/Inf are refused
/// before anything is written.
pub fn write_f32(path: &Path, shape: &[usize], data: &[f32]) -> Result<(), NpyError> {
    let err = |p| NpyError::new(path, p);
    check_len(data.len(), shape).map_err(err)?;
    check_finite(data, shape).map_err(err)?;
    write_typed(path, shape, data.iter().copied()).map_err(err)
}

/// Writes `data` as little-endian float64, atomically (same checks as [`write_f32`]).
pub fn write_f64(path: &Path, shape: &[usize], data: &[f64]) -> Result<(), NpyError> {
    let err = |p| NpyError::new(path, p);
    check_len(data.len(), shape).map_err(err)?;
    if let Some(i) = data.iter().position(|v| !v.is_finite()) {
        return Err(err(NpyProblem::NonFinite {
            index: unravel(i, shape),
            value: data[i],
        }));
    }
    write_typed(path, shape, data.iter().copied()).map_err(err)
}

fn write_typed<T>(
    path: &Path,
    shape: &[usize],
    data: impl Iterator<Item = T>,
) -> Result<(), NpyProblem>
where
    T: npyz::AutoSerialize,
{
    atomic_write(path, |w| encode_typed(w, shape, data))
}

/// The `.npy` file of `data` as bytes: what [`write_f32`] writes, for callers that send or stage
/// the bytes themselves (the exporter every door uses). `name` is the file named in errors.
pub fn f32_bytes(name: &str, shape: &[usize], data: &[f32]) -> Result<Vec<u8>, NpyError> {
    let err = |p| NpyError::new(Path::new(name), p);
    check_len(data.len(), shape).map_err(err)?;
    check_finite(data, shape).map_err(err)?;
    let mut out = Vec::new();
    encode_typed(&mut out, shape, data.iter().copied()).map_err(err)?;
    Ok(out)
}

fn encode_typed<T, W>(
    w: W,
    shape: &[usize],
    data: impl Iterator<Item = T>,
) -> Result<(), NpyProblem>
where
    T: npyz::AutoSerialize,
    W: std::io::Write,
{
    let shape: Vec<u64> = shape.iter().map(|&d| d as u64).collect();
    let mut writer = npyz::WriteOptions::<T>::new()
        .dtype(npyz::DType::Plain(little_endian::<T>()))
        .shape(&shape)
        .writer(w)
        .begin_nd()?;
    writer.extend(data)?;
    writer.finish()?;
    Ok(())
}

/// The little-endian type string of `T` (`<f4`/`<f8`) regardless of the machine's byte order.
fn little_endian<T: npyz::AutoSerialize>() -> npyz::TypeStr {
    match T::default_dtype() {
        npyz::DType::Plain(ts) => {
            let s = format!("<{}{}", ts.type_char(), ts.size_field());
            s.parse().unwrap_or(ts)
        }
        _ => unreachable!("float types have plain dtypes"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One reader over files of different sizes and kinds gives what `read_array` gives,
    /// errors included (the buffer only grows; stale bytes never leak into a later file).
    #[test]
    fn reader_reuse_matches_read_array() {
        let dir = tempfile::tempdir().unwrap();
        let big = dir.path().join("big.npy");
        let small = dir.path().join("small.npy");
        let wide = dir.path().join("wide.npy");
        let truncated = dir.path().join("truncated.npy");
        let nan = dir.path().join("nan.npy");
        let big_data: Vec<f32> = (0..40_000).map(|i| i as f32 * 0.5).collect();
        write_f32(&big, &[200, 200], &big_data).unwrap();
        write_f32(&small, &[2, 3], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
        write_f64(&wide, &[3], &[0.25, -1.5, 3.0]).unwrap();
        let bytes = std::fs::read(&small).unwrap();
        std::fs::write(&truncated, &bytes[..bytes.len() - 2]).unwrap();
        let mut nan_bytes = bytes.clone();
        let n = nan_bytes.len();
        nan_bytes[n - 4..].copy_from_slice(&f32::NAN.to_le_bytes());
        std::fs::write(&nan, &nan_bytes).unwrap();
        let missing = dir.path().join("missing.npy");

        let mut reader = NpyReader::default();
        let mut out = NpyArray::default();
        for path in [
            &big, &small, &truncated, &wide, &nan, &missing, &big, &small,
        ] {
            let got = reader.read_into(path, &mut out).map(|()| out.clone());
            match (got, read_array(path)) {
                (Ok(a), Ok(b)) => assert_eq!(a, b, "{}", path.display()),
                (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
                (a, b) => panic!("{}: {a:?} vs {b:?}", path.display()),
            }
        }
    }

    #[test]
    fn float64_is_read_as_f32() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.npy");
        write_f64(&path, &[2, 2], &[1.0, 2.5, -3.0, 4.0]).unwrap();
        let f = crate::io::motion_npy::read_features(&path).unwrap();
        assert_eq!(f.dim, 2);
        assert_eq!(f.data, vec![1.0, 2.5, -3.0, 4.0]);
    }

    #[test]
    fn nan_is_refused_on_write_without_output() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.npy");
        let err = write_f32(&path, &[2], &[1.0, f32::NAN]).unwrap_err();
        assert!(matches!(err.problem, NpyProblem::NonFinite { .. }));
        assert!(!path.exists());
    }

    #[test]
    fn fast_header_agrees_with_npyz() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("h.npy");
        for shape in [vec![3usize, 22, 3], vec![263], vec![0, 263], vec![]] {
            let n = shape.iter().product();
            write_f32(&path, &shape, &vec![0.5; n]).unwrap();
            let bytes = std::fs::read(&path).unwrap();
            let fast = fast_header(&bytes).expect("numpy-style header");
            assert_eq!(fast, npyz_header(&bytes).unwrap(), "{shape:?}");
        }
        // Unusual spacing and key order still parse; a Fortran header falls back.
        let text =
            b"\x93NUMPY\x01\x00\x39\x00{ 'shape' : (2,), 'fortran_order':False , 'descr':'>f8' }";
        let h = fast_header(text).unwrap();
        assert_eq!(h.shape, vec![2]);
        assert_eq!(
            h.dtype,
            FloatType {
                size: 8,
                big_endian: true
            }
        );
        assert!(fast_header(b"\x93NUMPY\x01\x00\x17\x00{'fortran_order': True}").is_none());
    }

    /// A version-2 header declaring 4 GiB in a 16-byte file is a corrupt header, not a 4 GiB
    /// allocation (npyz allocates the declared length before reading), from bytes and from a file.
    #[test]
    fn header_length_beyond_the_file_is_an_error_before_allocating() {
        let bytes = b"\x93NUMPY\x02\x00\xff\xff\xff\xff{'de";
        let expected = "not a valid .npy file (corrupt header): the header declares 4294967295 \
                        bytes but the file has 4 after the preamble";
        let err = read_array_from_bytes(bytes, "x.npy").unwrap_err();
        assert_eq!(err.problem.to_string(), expected);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.npy");
        std::fs::write(&path, bytes).unwrap();
        assert_eq!(read_shape(&path).unwrap_err().problem.to_string(), expected);
        // A version-1 header claims at most 64 KiB, still checked against the file.
        let err = read_array_from_bytes(b"\x93NUMPY\x01\x00\x00\x01{}", "y.npy").unwrap_err();
        assert!(
            err.to_string()
                .contains("declares 256 bytes but the file has 2"),
            "{err}"
        );
    }

    /// A header promising 10^12 elements in a small file is refused by size before any buffer
    /// is made for them.
    #[test]
    fn huge_shape_in_a_small_file_is_truncated_data() {
        let header = "{'descr': '<f4', 'fortran_order': False, 'shape': (1000000000000,), }";
        let mut huge = b"\x93NUMPY\x01\x00".to_vec();
        huge.extend_from_slice(&(header.len() as u16).to_le_bytes());
        huge.extend_from_slice(header.as_bytes());
        huge.extend_from_slice(&[0; 8]);
        let err = read_array_from_bytes(&huge, "h.npy").unwrap_err();
        assert!(
            matches!(
                err.problem,
                NpyProblem::Truncated {
                    expected: 4_000_000_000_000,
                    found: 8
                }
            ),
            "{err}"
        );
    }

    /// Fuzzing found it (fuzz/artifacts timeout): nested brackets made npyz's header parser
    /// backtrack for minutes; deep nesting is refused first, in bytes and in files.
    #[test]
    fn deeply_nested_header_is_refused_quickly() {
        let text = format!(
            "{{'descr': [({}'a', '<f2')], 'shape': (1,), 'fortran_order': False}}",
            "{".repeat(20)
        );
        let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
        bytes.extend_from_slice(&(text.len() as u16).to_le_bytes());
        bytes.extend_from_slice(text.as_bytes());
        let expected = "not a valid .npy file (corrupt header): brackets nested more than 8 deep \
                        (a numpy header nests a few)";
        let start = std::time::Instant::now();
        let err = read_array_from_bytes(&bytes, "n.npy").unwrap_err();
        assert_eq!(err.problem.to_string(), expected);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("n.npy");
        std::fs::write(&path, &bytes).unwrap();
        assert_eq!(read_shape(&path).unwrap_err().problem.to_string(), expected);
        assert!(start.elapsed().as_secs() < 1);
    }

    #[test]
    fn unravel_gives_multi_index() {
        assert_eq!(unravel(5, &[2, 3]), vec![1, 2]);
    }
}
