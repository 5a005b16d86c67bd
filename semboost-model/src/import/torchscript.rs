//! TorchScript archives (`torch.jit.save`, e.g. OpenAI's `ViT-B-32.pt`) read by state-dict name.
//!
//! A TorchScript archive is a zip whose `<name>/data.pkl` pickles the scripted module tree as
//! objects of `__torch__.*` classes (NEWOBJ + BUILD with a dict of attributes), with every tensor
//! a `torch._utils._rebuild_tensor_v2` call on a storage persisted as
//! `('storage', torch.HalfStorage, key, location, numel)` whose bytes are `<name>/data/<key>`.
//! burn-store's pickle reader turns plain `torch.nn.Module` objects into state dicts but refuses
//! scripted ones (their attributes carry tensors outside `_parameters`), so this module runs its
//! own small pickle machine: it only builds values, never calls anything, and names each tensor
//! by its attribute path — the names `torch.jit.load(f).state_dict()` gives
//! (`transformer.resblocks.0.attn.in_proj_weight`). Tensor attributes that are not parameters
//! (CLIP's `attn_mask`) are listed too; loaders read by name and ignore them.
//!
//! Untrusted input: every length is checked against the bytes left, the object walk has a depth
//! limit and no recursion, and a tensor's extent must fit its storage before anything is read.

use std::cell::RefCell;
use std::collections::{BTreeMap, HashMap, HashSet};
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use semboost_motion::limits::MAX_FILE_BYTES;

/// Deepest attribute nesting walked (module trees are a few tens deep).
pub const MAX_DEPTH: usize = 256;
/// Largest `data.pkl` read into memory.
const MAX_PICKLE_BYTES: u64 = 256 << 20;
/// Deflate expands data at most ~1032-fold; a zip entry claiming more than this times its
/// compressed size is not believed when sizing a buffer.
const RESERVE_RATIO: u64 = 1032;
/// Largest stack or memo the machine keeps (entries).
const MAX_ENTRIES: usize = 1 << 24;

/// Why an archive could not be read.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct ArchiveError {
    /// The archive.
    pub path: PathBuf,
    /// What went wrong, and where.
    pub message: String,
}

/// Element types of a stored tensor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ArchiveDtype {
    /// float32.
    F32,
    /// float16.
    F16,
    /// bfloat16.
    Bf16,
    /// float64.
    F64,
    /// Any integer or boolean type (not a weight).
    Other(usize),
}

impl ArchiveDtype {
    fn from_storage(name: &str) -> Option<Self> {
        Some(match name {
            "FloatStorage" => Self::F32,
            "HalfStorage" => Self::F16,
            "BFloat16Storage" => Self::Bf16,
            "DoubleStorage" => Self::F64,
            "LongStorage" => Self::Other(8),
            "IntStorage" => Self::Other(4),
            "ShortStorage" => Self::Other(2),
            "CharStorage" | "ByteStorage" | "BoolStorage" => Self::Other(1),
            _ => return None,
        })
    }

    /// Bytes per element.
    pub fn size(self) -> usize {
        match self {
            Self::F32 => 4,
            Self::F16 | Self::Bf16 => 2,
            Self::F64 => 8,
            Self::Other(n) => n,
        }
    }
}

/// One tensor of the archive, read on demand.
#[derive(Clone, Debug)]
pub struct ArchiveTensor {
    /// Element type.
    pub dtype: ArchiveDtype,
    /// Shape.
    pub shape: Vec<usize>,
    storage: String,
    offset: usize,
    stride: Vec<usize>,
}

/// An opened TorchScript archive.
pub struct TorchScriptArchive {
    path: PathBuf,
    prefix: String,
    zip: RefCell<zip::ZipArchive<File>>,
    storages: HashMap<String, (ArchiveDtype, usize)>,
    /// Tensors by state-dict name.
    pub tensors: BTreeMap<String, ArchiveTensor>,
}

impl std::fmt::Debug for TorchScriptArchive {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TorchScriptArchive")
            .field("path", &self.path)
            .field("tensors", &self.tensors.len())
            .finish()
    }
}

/// Whether `path` is a zip whose layout is TorchScript's (`*/constants.pkl` or `*/code/`),
/// as opposed to a `torch.save` zip. Unreadable files answer `false` (the caller's reader then
/// reports them).
pub fn is_torchscript_archive(path: &Path) -> bool {
    let Ok(file) = File::open(path) else {
        return false;
    };
    let Ok(zip) = zip::ZipArchive::new(file) else {
        return false;
    };
    let found = zip
        .file_names()
        .any(|name| name.is_ok_and(|n| n.ends_with("/constants.pkl") || n.contains("/code/")));
    found
}

impl TorchScriptArchive {
    /// Opens `path` and reads its module tree (not yet the tensor bytes).
    pub fn open(path: &Path) -> Result<Self, ArchiveError> {
        let err = |message: String| ArchiveError {
            path: path.to_path_buf(),
            message,
        };
        let file = File::open(path).map_err(|e| err(format!("cannot open: {e}")))?;
        let mut zip =
            zip::ZipArchive::new(file).map_err(|e| err(format!("not a zip archive: {e}")))?;
        let data_pkl = zip
            .file_names()
            .filter_map(Result::ok)
            .find(|n| n.ends_with("data.pkl") && n.matches('/').count() == 1)
            .map(|n| n.to_string())
            .ok_or_else(|| err("no <archive>/data.pkl: not a TorchScript archive".into()))?;
        let prefix = data_pkl.trim_end_matches("data.pkl").to_string();
        let bytes = read_entry(&mut zip, &data_pkl, MAX_PICKLE_BYTES)
            .map_err(|m| err(format!("{data_pkl}: {m}")))?;
        let mut machine = Machine::new(&bytes);
        let root = machine.run().map_err(|m| err(format!("{data_pkl}: {m}")))?;
        let mut tensors = BTreeMap::new();
        let found = collect_tensors(&root, &mut tensors);
        dismantle(vec![root]);
        found.map_err(|m| err(format!("{data_pkl}: {m}")))?;
        let mut archive = Self {
            path: path.to_path_buf(),
            prefix,
            zip: RefCell::new(zip),
            storages: std::mem::take(&mut machine.storages),
            tensors,
        };
        archive.check_extents()?;
        Ok(archive)
    }

    /// Checks that every tensor lies inside its storage, and each storage inside the archive.
    fn check_extents(&mut self) -> Result<(), ArchiveError> {
        let zip = self.zip.get_mut();
        for (name, t) in &self.tensors {
            let (dtype, numel) = self.storages[&t.storage];
            let entry = format!("{}data/{}", self.prefix, t.storage);
            let size = zip
                .by_name(&entry)
                .map(|f| f.size())
                .map_err(|e| ArchiveError {
                    path: self.path.clone(),
                    message: format!("tensor `{name}`: storage {entry} missing: {e}"),
                })?;
            let needed = storage_bytes(numel, dtype).ok_or_else(|| ArchiveError {
                path: self.path.clone(),
                message: format!(
                    "tensor `{name}`: storage {entry} of {numel} elements is larger than the \
                     {MAX_FILE_BYTES} bytes accepted (limits::MAX_FILE_BYTES)"
                ),
            })?;
            let extent = extent(&t.shape, &t.stride, t.offset);
            // More elements than the storage holds would be a broadcast view (stride 0): never
            // in a state dict, and its gathered copy could be any size.
            let count = t
                .shape
                .iter()
                .try_fold(1usize, |acc, &n| acc.checked_mul(n));
            if size < needed || extent.is_none_or(|e| e > numel) || count.is_none_or(|c| c > numel)
            {
                return Err(ArchiveError {
                    path: self.path.clone(),
                    message: format!(
                        "tensor `{name}` of shape {:?} does not fit its storage {entry} ({size} bytes)",
                        t.shape
                    ),
                });
            }
        }
        Ok(())
    }

    /// The archive's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Reads one tensor's elements, contiguous and little-endian, in `dtype`'s width.
    pub fn read(&self, name: &str) -> Result<Vec<u8>, ArchiveError> {
        let err = |message: String| ArchiveError {
            path: self.path.clone(),
            message,
        };
        let t = self
            .tensors
            .get(name)
            .ok_or_else(|| err(format!("no tensor `{name}`")))?;
        let (dtype, numel) = self.storages[&t.storage];
        let entry = format!("{}data/{}", self.prefix, t.storage);
        // `open` checked the size (check_extents).
        let limit = storage_bytes(numel, dtype).unwrap_or(MAX_FILE_BYTES);
        let bytes = read_entry(&mut self.zip.borrow_mut(), &entry, limit)
            .map_err(|m| err(format!("{entry}: {m}")))?;
        // The zip's size claim was checked in `open`; what it really holds may be less.
        if (bytes.len() as u64) < limit {
            return Err(err(format!(
                "{entry}: holds {} bytes, its {numel} elements need {limit}",
                bytes.len()
            )));
        }
        Ok(gather(&bytes, t, dtype.size()))
    }
}

/// Bytes of a storage of `numel` elements, `None` beyond [`MAX_FILE_BYTES`] (or `u64`).
fn storage_bytes(numel: usize, dtype: ArchiveDtype) -> Option<u64> {
    (numel as u64)
        .checked_mul(dtype.size() as u64)
        .filter(|&b| b <= MAX_FILE_BYTES)
}

fn read_entry(zip: &mut zip::ZipArchive<File>, name: &str, limit: u64) -> Result<Vec<u8>, String> {
    let file = zip.by_name(name).map_err(|e| e.to_string())?;
    let size = file.size();
    if size > limit {
        return Err(format!("{size} bytes, more than the {limit} expected"));
    }
    // The size is the zip's own claim: reserve no more than the compressed bytes could plausibly
    // hold, and let the read (capped at `limit`) grow the buffer to what is really there.
    let reserve = size.min(file.compressed_size().saturating_mul(RESERVE_RATIO));
    let mut bytes = Vec::with_capacity(reserve as usize);
    file.take(limit)
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    Ok(bytes)
}

/// One past the largest element index a strided view touches (`None` on overflow).
fn extent(shape: &[usize], stride: &[usize], offset: usize) -> Option<usize> {
    if shape.contains(&0) {
        return Some(offset);
    }
    shape
        .iter()
        .zip(stride)
        .try_fold(offset, |acc, (&n, &s)| {
            acc.checked_add((n - 1).checked_mul(s)?)
        })?
        .checked_add(1)
}

/// Copies a strided view out of its storage bytes, row-major.
fn gather(storage: &[u8], t: &ArchiveTensor, width: usize) -> Vec<u8> {
    let count: usize = t.shape.iter().product();
    let mut out = Vec::with_capacity(count * width);
    let mut index = vec![0usize; t.shape.len()];
    for _ in 0..count {
        let element = t.offset
            + index
                .iter()
                .zip(&t.stride)
                .map(|(i, s)| i * s)
                .sum::<usize>();
        out.extend_from_slice(&storage[element * width..(element + 1) * width]);
        for d in (0..index.len()).rev() {
            index[d] += 1;
            if index[d] < t.shape[d] {
                break;
            }
            index[d] = 0;
        }
    }
    out
}

/// A pickled value.
#[derive(Clone, Debug)]
enum Value {
    None,
    Bool,
    Int(i64),
    Float,
    Str(String),
    Bytes,
    Tuple(Rc<Vec<Value>>),
    List(Rc<RefCell<Vec<Value>>>),
    Dict(Rc<RefCell<Vec<(Value, Value)>>>),
    Global(Rc<str>),
    /// A NEWOBJ / opaque REDUCE result; BUILD sets its state.
    Object(Rc<RefCell<Object>>),
    Storage(String),
    Tensor(Rc<ArchiveTensor>),
    Mark,
}

/// An instance (of any class: the reader never needs to know which); BUILD sets its state.
#[derive(Debug)]
struct Object {
    state: Option<Value>,
}

fn new_object() -> Value {
    Value::Object(Rc::new(RefCell::new(Object { state: None })))
}

/// The pickle machine: values only, no calls.
struct Machine<'a> {
    bytes: &'a [u8],
    pos: usize,
    stack: Vec<Value>,
    memo: HashMap<u32, Value>,
    storages: HashMap<String, (ArchiveDtype, usize)>,
}

impl Drop for Machine<'_> {
    fn drop(&mut self) {
        let mut values = std::mem::take(&mut self.stack);
        values.extend(self.memo.drain().map(|(_, v)| v));
        dismantle(values);
    }
}

/// Drops a value graph without recursion: a hostile pickle can nest containers millions deep,
/// and the default recursive drop would overflow the stack. A container whose last handle is
/// taken here gives its children to the work list; shared ones wait for their last handle.
fn dismantle(mut work: Vec<Value>) {
    while let Some(value) = work.pop() {
        match value {
            Value::Tuple(rc) => {
                if let Ok(items) = Rc::try_unwrap(rc) {
                    work.extend(items);
                }
            }
            Value::List(rc) => {
                if let Ok(cell) = Rc::try_unwrap(rc) {
                    work.extend(cell.into_inner());
                }
            }
            Value::Dict(rc) => {
                if let Ok(cell) = Rc::try_unwrap(rc) {
                    work.extend(cell.into_inner().into_iter().flat_map(|(k, v)| [k, v]));
                }
            }
            Value::Object(rc) => {
                if let Ok(cell) = Rc::try_unwrap(rc) {
                    work.extend(cell.into_inner().state);
                }
            }
            _ => {}
        }
    }
}

impl<'a> Machine<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Self {
            bytes,
            pos: 0,
            stack: Vec::new(),
            memo: HashMap::new(),
            storages: HashMap::new(),
        }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| format!("truncated at byte {} (needs {n} more)", self.pos))?;
        let out = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(out)
    }

    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }

    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }

    fn line(&mut self) -> Result<String, String> {
        let rest = &self.bytes[self.pos..];
        let end = rest
            .iter()
            .position(|&b| b == b'\n')
            .ok_or("unterminated text line")?;
        let text = String::from_utf8_lossy(&rest[..end]).into_owned();
        self.pos += end + 1;
        Ok(text)
    }

    fn string(&mut self, n: usize) -> Result<Value, String> {
        let raw = self.take(n)?;
        Ok(Value::Str(String::from_utf8_lossy(raw).into_owned()))
    }

    fn push(&mut self, v: Value) -> Result<(), String> {
        if self.stack.len() >= MAX_ENTRIES {
            return Err("pickle stack too deep".into());
        }
        self.stack.push(v);
        Ok(())
    }

    fn pop(&mut self) -> Result<Value, String> {
        self.stack
            .pop()
            .ok_or_else(|| "pickle stack underflow".into())
    }

    fn pop_mark(&mut self) -> Result<Vec<Value>, String> {
        let at = self
            .stack
            .iter()
            .rposition(|v| matches!(v, Value::Mark))
            .ok_or("no MARK on the pickle stack")?;
        let items = self.stack.split_off(at + 1);
        self.stack.pop();
        Ok(items)
    }

    fn top(&mut self) -> Result<&mut Value, String> {
        self.stack
            .last_mut()
            .ok_or_else(|| "empty pickle stack".into())
    }

    fn memo_put(&mut self, idx: u32) -> Result<(), String> {
        if self.memo.len() >= MAX_ENTRIES {
            return Err("pickle memo too large".into());
        }
        let v = self.stack.last().ok_or("PUT on an empty stack")?.clone();
        self.memo.insert(idx, v);
        Ok(())
    }

    fn memo_get(&mut self, idx: u32) -> Result<(), String> {
        let v = self
            .memo
            .get(&idx)
            .cloned()
            .ok_or_else(|| format!("memo entry {idx} is not defined"))?;
        self.push(v)
    }

    fn run(&mut self) -> Result<Value, String> {
        loop {
            let op = self.u8()?;
            match op {
                0x80 => {
                    self.u8()?;
                }
                0x95 => {
                    self.take(8)?;
                }
                b'.' => return self.pop(),
                b'(' => self.push(Value::Mark)?,
                b')' => self.push(Value::Tuple(Rc::new(Vec::new())))?,
                b't' => {
                    let items = self.pop_mark()?;
                    self.push(Value::Tuple(Rc::new(items)))?
                }
                0x85..=0x87 => {
                    let n = (op - 0x84) as usize;
                    if self.stack.len() < n {
                        return Err("TUPLE with too few items".into());
                    }
                    let items = self.stack.split_off(self.stack.len() - n);
                    self.push(Value::Tuple(Rc::new(items)))?
                }
                b']' => self.push(Value::List(Rc::default()))?,
                b'l' => {
                    let items = self.pop_mark()?;
                    self.push(Value::List(Rc::new(RefCell::new(items))))?
                }
                b'a' => {
                    let v = self.pop()?;
                    self.append(vec![v])?
                }
                b'e' => {
                    let items = self.pop_mark()?;
                    self.append(items)?
                }
                b'}' => self.push(Value::Dict(Rc::default()))?,
                b'd' => {
                    let items = self.pop_mark()?;
                    let dict = Value::Dict(Rc::default());
                    self.push(dict)?;
                    self.set_items(items)?
                }
                b's' => {
                    let value = self.pop()?;
                    let key = self.pop()?;
                    self.set_items(vec![key, value])?
                }
                b'u' => {
                    let items = self.pop_mark()?;
                    self.set_items(items)?
                }
                0x8f => self.push(Value::List(Rc::default()))?,
                0x90 => {
                    let items = self.pop_mark()?;
                    self.append(items)?
                }
                0x91 => {
                    let items = self.pop_mark()?;
                    self.push(Value::List(Rc::new(RefCell::new(items))))?
                }
                b'J' => {
                    let v = i32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes"));
                    self.push(Value::Int(v.into()))?
                }
                b'K' => {
                    let v = self.u8()?;
                    self.push(Value::Int(v.into()))?
                }
                b'M' => {
                    let v = u16::from_le_bytes(self.take(2)?.try_into().expect("2 bytes"));
                    self.push(Value::Int(v.into()))?
                }
                0x8a => {
                    let n = self.u8()? as usize;
                    let raw = self.take(n)?;
                    self.push(long_value(raw))?
                }
                0x8b => {
                    let n = self.u32()? as usize;
                    let raw = self.take(n)?;
                    self.push(long_value(raw))?
                }
                b'G' => {
                    self.take(8)?;
                    self.push(Value::Float)?
                }
                b'I' => {
                    let text = self.line()?;
                    let v = match text.as_str() {
                        "00" => Value::Bool,
                        "01" => Value::Bool,
                        t => Value::Int(t.parse().map_err(|_| format!("bad INT `{t}`"))?),
                    };
                    self.push(v)?
                }
                0x88 => self.push(Value::Bool)?,
                0x89 => self.push(Value::Bool)?,
                b'N' => self.push(Value::None)?,
                b'X' => {
                    let n = self.u32()? as usize;
                    let v = self.string(n)?;
                    self.push(v)?
                }
                0x8c | b'U' => {
                    let n = self.u8()? as usize;
                    let v = self.string(n)?;
                    self.push(v)?
                }
                0x8d | 0x8e => {
                    let n = u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes"));
                    let n = usize::try_from(n).map_err(|_| "string length overflows")?;
                    let v = self.string(n)?;
                    self.push(v)?
                }
                b'T' => {
                    let n = self.u32()? as usize;
                    let v = self.string(n)?;
                    self.push(v)?
                }
                b'B' => {
                    let n = self.u32()? as usize;
                    self.take(n)?;
                    self.push(Value::Bytes)?
                }
                b'C' => {
                    let n = self.u8()? as usize;
                    self.take(n)?;
                    self.push(Value::Bytes)?
                }
                b'c' => {
                    let module = self.line()?;
                    let name = self.line()?;
                    self.push(Value::Global(format!("{module}.{name}").into()))?
                }
                0x93 => {
                    let name = self.pop()?;
                    let module = self.pop()?;
                    match (module, name) {
                        (Value::Str(m), Value::Str(n)) => {
                            self.push(Value::Global(format!("{m}.{n}").into()))?
                        }
                        _ => return Err("STACK_GLOBAL needs two strings".into()),
                    }
                }
                0x81 => {
                    let _args = self.pop()?;
                    let class = self.pop()?;
                    if !matches!(class, Value::Global(_)) {
                        return Err("NEWOBJ of something that is not a class".into());
                    }
                    self.push(new_object())?
                }
                b'R' => {
                    let args = self.pop()?;
                    let callable = self.pop()?;
                    let v = self.reduce(callable, args)?;
                    self.push(v)?
                }
                b'b' => {
                    let state = self.pop()?;
                    self.build(state)?
                }
                b'q' => {
                    let i = self.u8()?;
                    self.memo_put(i.into())?
                }
                b'r' => {
                    let i = self.u32()?;
                    self.memo_put(i)?
                }
                0x94 => {
                    let i = u32::try_from(self.memo.len()).map_err(|_| "memo overflow")?;
                    self.memo_put(i)?
                }
                b'h' => {
                    let i = self.u8()?;
                    self.memo_get(i.into())?
                }
                b'j' => {
                    let i = self.u32()?;
                    self.memo_get(i)?
                }
                b'Q' => {
                    let pid = self.pop()?;
                    let v = self.persistent(pid)?;
                    self.push(v)?
                }
                b'0' => {
                    self.pop()?;
                }
                b'1' => {
                    self.pop_mark()?;
                }
                b'2' => {
                    let v = self.top()?.clone();
                    self.push(v)?
                }
                other => {
                    return Err(format!(
                        "unsupported pickle opcode 0x{other:02x} at byte {}",
                        self.pos - 1
                    ))
                }
            }
        }
    }

    fn append(&mut self, items: Vec<Value>) -> Result<(), String> {
        match self.top()? {
            Value::List(list) => {
                list.borrow_mut().extend(items);
                Ok(())
            }
            _ => Err("APPEND to something that is not a list".into()),
        }
    }

    fn set_items(&mut self, items: Vec<Value>) -> Result<(), String> {
        if items.len() % 2 != 0 {
            return Err("SETITEMS with an odd number of items".into());
        }
        let Value::Dict(dict) = self.top()? else {
            return Err("SETITEMS on something that is not a dict".into());
        };
        let mut dict = dict.borrow_mut();
        let mut it = items.into_iter();
        while let (Some(k), Some(v)) = (it.next(), it.next()) {
            dict.push((k, v));
        }
        Ok(())
    }

    fn build(&mut self, state: Value) -> Result<(), String> {
        match self.top()? {
            Value::Object(obj) => {
                obj.borrow_mut().state = Some(state);
                Ok(())
            }
            Value::Dict(dict) => {
                if let Value::Dict(update) = state {
                    let update = update.borrow().clone();
                    dict.borrow_mut().extend(update);
                }
                Ok(())
            }
            // Other built values (tensors with a state, lists) keep what they have.
            _ => Ok(()),
        }
    }

    /// `('storage', torch.HalfStorage, key, location, numel)`.
    fn persistent(&mut self, pid: Value) -> Result<Value, String> {
        let Value::Tuple(fields) = pid else {
            return Err("persistent id is not a tuple".into());
        };
        let (Some(Value::Str(kind)), Some(Value::Global(class)), Some(Value::Str(key))) =
            (fields.first(), fields.get(1), fields.get(2))
        else {
            return Err("persistent id is not ('storage', class, key, …)".into());
        };
        let numel = match fields.get(4) {
            Some(Value::Int(n)) if *n >= 0 => *n as usize,
            _ => return Err(format!("storage {key}: element count missing")),
        };
        if kind != "storage" {
            return Err(format!("persistent id of kind `{kind}`"));
        }
        let storage_name = class.rsplit('.').next().unwrap_or_default();
        let dtype = ArchiveDtype::from_storage(storage_name)
            .ok_or_else(|| format!("storage {key}: unsupported type {class}"))?;
        numel
            .checked_mul(dtype.size())
            .ok_or_else(|| format!("storage {key}: size overflows"))?;
        self.storages.insert(key.clone(), (dtype, numel));
        Ok(Value::Storage(key.clone()))
    }

    fn reduce(&mut self, callable: Value, args: Value) -> Result<Value, String> {
        let Value::Global(name) = callable else {
            return Err("REDUCE of something that is not a global".into());
        };
        let fields = match &args {
            Value::Tuple(f) => f.clone(),
            _ => Rc::new(Vec::new()),
        };
        match &*name {
            "torch._utils._rebuild_tensor_v2" | "torch._utils._rebuild_tensor" => {
                self.rebuild_tensor(&fields)
            }
            "torch._utils._rebuild_parameter" | "torch._utils._rebuild_parameter_with_state" => {
                fields
                    .first()
                    .cloned()
                    .ok_or_else(|| "_rebuild_parameter without data".into())
            }
            "collections.OrderedDict" => Ok(Value::Dict(Rc::default())),
            _ => Ok(new_object()),
        }
    }

    fn rebuild_tensor(&mut self, fields: &[Value]) -> Result<Value, String> {
        let Some(Value::Storage(storage)) = fields.first() else {
            return Err("_rebuild_tensor_v2 without a storage".into());
        };
        let offset = match fields.get(1) {
            Some(Value::Int(o)) if *o >= 0 => *o as usize,
            _ => return Err("_rebuild_tensor_v2: bad storage offset".into()),
        };
        let shape = int_tuple(fields.get(2)).ok_or("_rebuild_tensor_v2: bad size")?;
        let stride = int_tuple(fields.get(3)).ok_or("_rebuild_tensor_v2: bad stride")?;
        if shape.len() != stride.len() {
            return Err("_rebuild_tensor_v2: size and stride differ in rank".into());
        }
        let (dtype, _) = self.storages[storage];
        Ok(Value::Tensor(Rc::new(ArchiveTensor {
            dtype,
            shape,
            storage: storage.clone(),
            offset,
            stride,
        })))
    }
}

fn int_tuple(v: Option<&Value>) -> Option<Vec<usize>> {
    let Some(Value::Tuple(items)) = v else {
        return None;
    };
    items
        .iter()
        .map(|x| match x {
            Value::Int(n) if *n >= 0 => Some(*n as usize),
            _ => None,
        })
        .collect()
}

/// LONG1/LONG4 little-endian two's complement; wider than 8 bytes is kept as a float-free
/// placeholder (no weight needs it).
fn long_value(raw: &[u8]) -> Value {
    if raw.len() > 8 {
        return Value::Bytes;
    }
    let mut buf = if raw.last().is_some_and(|b| b & 0x80 != 0) {
        [0xffu8; 8]
    } else {
        [0u8; 8]
    };
    buf[..raw.len()].copy_from_slice(raw);
    Value::Int(i64::from_le_bytes(buf))
}

/// Names every tensor reachable from `root` by its attribute path, iteratively.
fn collect_tensors(root: &Value, out: &mut BTreeMap<String, ArchiveTensor>) -> Result<(), String> {
    let mut seen: HashSet<usize> = HashSet::new();
    let mut pending: Vec<(String, Value, usize)> = vec![(String::new(), root.clone(), 0)];
    while let Some((name, value, depth)) = pending.pop() {
        if depth > MAX_DEPTH {
            return Err(format!(
                "modules nested deeper than {MAX_DEPTH} at `{name}`"
            ));
        }
        let join = |key: &str| {
            if name.is_empty() {
                key.to_string()
            } else {
                format!("{name}.{key}")
            }
        };
        match value {
            Value::Tensor(t) => {
                out.entry(name).or_insert_with(|| (*t).clone());
            }
            Value::Object(obj) => {
                if !seen.insert(Rc::as_ptr(&obj) as usize) {
                    continue;
                }
                if let Some(state) = obj.borrow().state.clone() {
                    pending.push((name, state, depth + 1));
                }
            }
            Value::Dict(dict) => {
                if !seen.insert(Rc::as_ptr(&dict) as usize) {
                    continue;
                }
                for (k, v) in dict.borrow().iter() {
                    let key = match k {
                        Value::Str(s) => s.clone(),
                        Value::Int(i) => i.to_string(),
                        _ => continue,
                    };
                    pending.push((join(&key), v.clone(), depth + 1));
                }
            }
            _ => {}
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strided_views_gather_in_row_major_order() {
        // A 2x3 storage read as its transpose (3x2, stride (1, 3)).
        let storage: Vec<u8> = (0u8..6).collect();
        let t = ArchiveTensor {
            dtype: ArchiveDtype::Other(1),
            shape: vec![3, 2],
            storage: "0".into(),
            offset: 0,
            stride: vec![1, 3],
        };
        assert_eq!(gather(&storage, &t, 1), vec![0, 3, 1, 4, 2, 5]);
        assert_eq!(extent(&[3, 2], &[1, 3], 0), Some(6));
        assert_eq!(extent(&[3, 2], &[1, 3], 1), Some(7));
        assert_eq!(extent(&[usize::MAX, 2], &[2, 1], 0), None);
    }

    /// A one-tensor TorchScript archive: tensor `w` of `shape`/`stride` on a float32 storage
    /// declaring `numel` elements, whose data entry holds `data_bytes` bytes.
    fn archive(
        dir: &Path,
        numel: i64,
        shape: &[i32],
        stride: &[i32],
        data_bytes: usize,
    ) -> PathBuf {
        use std::io::Write;
        let uni = |s: &str| [&[b'X'][..], &(s.len() as u32).to_le_bytes(), s.as_bytes()].concat();
        let ints = |xs: &[i32]| {
            let mut t = vec![b'('];
            for x in xs {
                t.push(b'J');
                t.extend_from_slice(&x.to_le_bytes());
            }
            t.push(b't');
            t
        };
        let mut pkl = b"\x80\x02c__torch__\nTiny\n)\x81}(".to_vec();
        pkl.extend(uni("w"));
        pkl.extend_from_slice(b"ctorch._utils\n_rebuild_tensor_v2\n((");
        pkl.extend(uni("storage"));
        pkl.extend_from_slice(b"ctorch\nFloatStorage\n");
        pkl.extend(uni("0"));
        pkl.extend(uni("cpu"));
        pkl.extend_from_slice(&[0x8a, 8]); // LONG1, 8 bytes
        pkl.extend_from_slice(&numel.to_le_bytes());
        pkl.extend_from_slice(b"tQK\x00");
        pkl.extend(ints(shape));
        pkl.extend(ints(stride));
        pkl.extend_from_slice(b"\x89ccollections\nOrderedDict\n)RtRub.");
        let path = dir.join("tiny.pt");
        let mut zip = zip::ZipWriter::new(File::create(&path).unwrap());
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Stored);
        for (name, bytes) in [
            ("tiny/data.pkl", pkl),
            ("tiny/constants.pkl", b"\x80\x02).".to_vec()),
            ("tiny/data/0", vec![0u8; data_bytes]),
        ] {
            zip.start_file(name, options).unwrap();
            zip.write_all(&bytes).unwrap();
        }
        zip.finish().unwrap();
        path
    }

    #[test]
    fn a_small_archive_reads() {
        let dir = tempfile::tempdir().unwrap();
        let archive =
            TorchScriptArchive::open(&archive(dir.path(), 6, &[3, 2], &[1, 3], 24)).unwrap();
        assert_eq!(archive.tensors["w"].shape, vec![3, 2]);
        assert_eq!(archive.read("w").unwrap().len(), 24);
    }

    /// A stride-0 view of 10^12 elements on a one-element storage passed the extent check and
    /// sized a 4 TB buffer; a view must not have more elements than its storage.
    #[test]
    fn a_view_larger_than_its_storage_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = archive(dir.path(), 1, &[1_000_000, 1_000_000], &[0, 0], 4);
        let err = TorchScriptArchive::open(&path).unwrap_err();
        assert!(
            err.message
                .contains("tensor `w` of shape [1000000, 1000000] does not fit its storage"),
            "{err}"
        );
    }

    /// A storage of 2^31 float32 elements (8 GiB) is refused before any of it is read.
    #[test]
    fn a_storage_beyond_the_file_limit_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = archive(dir.path(), 1 << 31, &[2], &[1], 8);
        let err = TorchScriptArchive::open(&path).unwrap_err();
        assert!(
            err.message
                .contains("larger than the 4294967296 bytes accepted (limits::MAX_FILE_BYTES)"),
            "{err}"
        );
    }

    /// Fuzzing found it: a stored zip entry claiming 24 bytes with a compressed size of 0 read
    /// as 0 bytes, and gathering the tensor from it panicked out of bounds.
    #[test]
    fn a_storage_shorter_than_its_zip_claim_is_an_error() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../testdata/fuzz/torchscript_short_storage.pt");
        let archive = TorchScriptArchive::open(&path).unwrap();
        let errors: Vec<String> = archive
            .tensors
            .keys()
            .filter_map(|name| archive.read(name).err())
            .map(|e| e.message)
            .collect();
        assert_eq!(
            errors,
            ["tiny/data/0: holds 0 bytes, its 6 elements need 24"]
        );
    }

    #[test]
    fn long_values_are_signed_little_endian() {
        assert!(matches!(long_value(&[0xff]), Value::Int(-1)));
        assert!(matches!(long_value(&[0x00, 0x01]), Value::Int(256)));
    }

    #[test]
    fn truncated_and_unknown_pickles_are_errors_not_panics() {
        for bytes in [
            &b"\x80\x02X\xff\xff\xff\x7f"[..],
            b"\x80\x02}q",
            b"\xfe",
            b"",
            b"t.",
        ] {
            assert!(Machine::new(bytes).run().is_err(), "{bytes:?}");
        }
    }

    #[test]
    fn deep_nesting_is_refused_without_recursion() {
        // 10 000 nested dicts: {"a": {"a": ...}}.
        let mut root = Value::Dict(Rc::default());
        for _ in 0..10_000 {
            root = Value::Dict(Rc::new(RefCell::new(vec![(Value::Str("a".into()), root)])));
        }
        let err = collect_tensors(&root, &mut BTreeMap::new()).unwrap_err();
        assert!(err.contains("deeper than"), "{err}");
        dismantle(vec![root]);
    }

    #[test]
    fn a_pickle_nesting_a_million_lists_parses_and_drops() {
        // `]` then (`]` `a`)… would make each list the last item of the one before.
        let mut bytes = vec![0x80, 2];
        for _ in 0..1_000_000 {
            bytes.push(b']');
        }
        for _ in 0..999_999 {
            bytes.push(b'a');
        }
        bytes.push(b'.');
        let root = Machine::new(&bytes).run().unwrap();
        dismantle(vec![root]);
    }
}
