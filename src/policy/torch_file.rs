//! Reading the named tensors of a libtorch `save_multi` file (what tch's
//! `Tensor::save_multi` writes: `policy.pt`, `checkpoint.pt`) without
//! libtorch.
//!
//! The file is a ZIP archive of stored (uncompressed) entries, the layout
//! of a TorchScript module: `PREFIX/data.pkl`, a pickle (protocol 2) of a
//! module object whose state is a dict of name -> tensor, each tensor a
//! `torch._utils._rebuild_tensor_v2` call on a persistent storage key, and
//! `PREFIX/data/KEY`, each storage's raw little-endian bytes. We read
//! exactly that subset: the ZIP central directory (every entry's CRC-32 is
//! checked, so a damaged file is refused, not misread) and the pickle
//! opcodes this structure uses. Anything else is an error that says what
//! was found.

use std::collections::HashMap;

/// The element type of a stored tensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dtype {
    F32,
    F64,
    U8,
    I64,
}

impl Dtype {
    fn from_storage(name: &str) -> Option<Self> {
        match name {
            "FloatStorage" => Some(Self::F32),
            "DoubleStorage" => Some(Self::F64),
            "ByteStorage" => Some(Self::U8),
            "LongStorage" => Some(Self::I64),
            _ => None,
        }
    }
    fn size(self) -> usize {
        match self {
            Self::U8 => 1,
            Self::F32 => 4,
            Self::F64 | Self::I64 => 8,
        }
    }
}

/// One named tensor: its shape and its contiguous element bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredTensor {
    pub dtype: Dtype,
    pub shape: Vec<usize>,
    /// Little-endian elements, `numel * dtype size` bytes.
    bytes: Vec<u8>,
}

impl StoredTensor {
    pub fn numel(&self) -> usize {
        self.shape.iter().product()
    }
    /// The elements as f32 (None unless the tensor is f32).
    pub fn to_f32(&self) -> Option<Vec<f32>> {
        (self.dtype == Dtype::F32)
            .then(|| self.bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect())
    }
    /// The elements as bytes (None unless the tensor is u8).
    pub fn as_u8(&self) -> Option<&[u8]> {
        (self.dtype == Dtype::U8).then_some(&self.bytes[..])
    }
}

/// Reads every named tensor of a `save_multi` file's bytes, in file order.
/// The error says what is wrong (the caller adds the path).
pub fn read_tensors(bytes: &[u8]) -> Result<Vec<(String, StoredTensor)>, String> {
    let entries = zip_entries(bytes)?;
    let pkl = entries
        .keys()
        .find(|k| k.ends_with("/data.pkl") && k.matches('/').count() == 1)
        .cloned()
        .ok_or("no data.pkl entry: not a libtorch tensor archive")?;
    let prefix = &pkl[..pkl.len() - "data.pkl".len()];
    let root = Unpickler::new(entries[&pkl]).run()?;
    let state = match root {
        Value::Object { state, .. } => *state,
        other => return Err(format!("data.pkl holds {}, expected a module object", other.kind())),
    };
    let Value::Dict(items) = state else {
        return Err(format!("the module's state is {}, expected a dict of tensors", state.kind()));
    };
    let mut out = Vec::with_capacity(items.len());
    for (k, v) in items {
        let Value::Str(name) = k else { return Err(format!("a tensor name is {}, expected a string", k.kind())) };
        let t = tensor_of(&name, v, |key| entries.get(&format!("{prefix}data/{key}")).copied())?;
        out.push((name, t));
    }
    Ok(out)
}

/// A `_rebuild_tensor_v2(storage, offset, size, stride, ...)` value as a
/// contiguous tensor.
fn tensor_of<'a>(
    name: &str,
    v: Value,
    storage_bytes: impl Fn(&str) -> Option<&'a [u8]>,
) -> Result<StoredTensor, String> {
    let bad = |what: String| format!("tensor '{name}': {what}");
    let Value::Call { func, args } = v else { return Err(bad(format!("{}, expected a tensor", v.kind()))) };
    if func != "torch._utils._rebuild_tensor_v2" {
        return Err(bad(format!("built by {func}, expected torch._utils._rebuild_tensor_v2")));
    }
    let Value::Tuple(args) = *args else { return Err(bad("arguments are not a tuple".into())) };
    let [storage, offset, size, stride, ..] = &args[..] else {
        return Err(bad(format!("{} arguments, expected at least 4", args.len())));
    };
    let Value::Storage { dtype, key, numel } = storage else {
        return Err(bad(format!("storage is {}", storage.kind())));
    };
    let ints = |v: &Value, what: &str| -> Result<Vec<usize>, String> {
        match v {
            Value::Tuple(xs) => xs
                .iter()
                .map(|x| match x {
                    Value::Int(i) if *i >= 0 => Ok(*i as usize),
                    other => Err(bad(format!("{what} holds {}", other.kind()))),
                })
                .collect(),
            other => Err(bad(format!("{what} is {}", other.kind()))),
        }
    };
    let offset = match offset {
        Value::Int(i) if *i >= 0 => *i as usize,
        other => return Err(bad(format!("storage offset is {}", other.kind()))),
    };
    let (shape, stride) = (ints(size, "size")?, ints(stride, "stride")?);
    if shape.len() != stride.len() {
        return Err(bad(format!("{} sizes but {} strides", shape.len(), stride.len())));
    }
    // Row-major contiguous strides only (what save_multi writes for our tensors).
    let mut expect = 1usize;
    for (s, st) in shape.iter().zip(&stride).rev() {
        if *s > 1 && *st != expect {
            return Err(bad(format!("strides {stride:?} for shape {shape:?} are not contiguous")));
        }
        expect = expect.saturating_mul(*s);
    }
    let n: usize = shape.iter().product();
    let raw = storage_bytes(key).ok_or_else(|| bad(format!("storage data/{key} is missing")))?;
    let size_of = dtype.size();
    if raw.len() != numel.saturating_mul(size_of) {
        return Err(bad(format!("storage data/{key} has {} bytes for {numel} elements of {size_of} bytes", raw.len())));
    }
    let end = offset.checked_add(n).filter(|&e| e <= *numel).ok_or_else(|| {
        bad(format!("elements {offset}..{} lie outside storage data/{key} of {numel}", offset.saturating_add(n)))
    })?;
    Ok(StoredTensor { dtype: *dtype, shape, bytes: raw[offset * size_of..end * size_of].to_vec() })
}

fn u16_at(b: &[u8], at: usize) -> Option<usize> {
    b.get(at..at + 2).map(|s| u16::from_le_bytes([s[0], s[1]]) as usize)
}
fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    b.get(at..at + 4).map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
}

/// The stored entries of a ZIP archive, by name, each CRC-checked; the
/// TorchScript sources under `code/`, which may be deflated, are left out.
fn zip_entries(b: &[u8]) -> Result<HashMap<String, &[u8]>, String> {
    const EOCD: u32 = 0x0605_4b50;
    const CENTRAL: u32 = 0x0201_4b50;
    const LOCAL: u32 = 0x0403_4b50;
    if b.len() < 22 || u32_at(b, 0) != Some(LOCAL) {
        return Err("not a ZIP archive (the format libtorch saves tensors in)".into());
    }
    // The end-of-central-directory record: 22 bytes plus a comment of up to 64 KiB.
    let lowest = b.len().saturating_sub(22 + 0xFFFF);
    let eocd = (lowest..=b.len() - 22)
        .rev()
        .find(|&i| u32_at(b, i) == Some(EOCD))
        .ok_or("no end-of-central-directory record: the archive is truncated")?;
    let count = u16_at(b, eocd + 10).unwrap_or(0);
    let cd_size = u32_at(b, eocd + 12).unwrap_or(0) as usize;
    let mut at = u32_at(b, eocd + 16).unwrap_or(0) as usize;
    if at.checked_add(cd_size).is_none_or(|end| end > eocd) {
        return Err(format!("the central directory ({cd_size} bytes at {at}) runs past its end record"));
    }
    let mut out = HashMap::new();
    for i in 0..count {
        let bad = |what: &str| format!("ZIP entry {i}: {what}");
        if u32_at(b, at) != Some(CENTRAL) {
            return Err(bad("bad central directory record"));
        }
        let field = |off: usize| u16_at(b, at + off).ok_or_else(|| bad("central record cut short"));
        let (method, name_len, extra_len, comment_len) = (field(10)?, field(28)?, field(30)?, field(32)?);
        let crc = u32_at(b, at + 16).ok_or_else(|| bad("central record cut short"))?;
        let size = u32_at(b, at + 20).ok_or_else(|| bad("central record cut short"))? as usize;
        let local = u32_at(b, at + 42).ok_or_else(|| bad("central record cut short"))? as usize;
        let name = b.get(at + 46..at + 46 + name_len).ok_or_else(|| bad("name cut short"))?;
        let name = String::from_utf8(name.to_vec()).map_err(|_| bad("name is not UTF-8"))?;
        let bad = |what: String| format!("ZIP entry {name}: {what}");
        if method != 0 {
            // libtorch deflates a TorchScript archive's `code/` sources once
            // they pass a couple of hundred bytes (a checkpoint's seven
            // tensors do); we never read them. Tensors and their pickle are
            // always stored, so a compressed one means a foreign writer.
            if name.contains("/code/") {
                at += 46 + name_len + extra_len + comment_len;
                continue;
            }
            return Err(bad(format!("compression method {method}; libtorch stores tensors uncompressed")));
        }
        if u32_at(b, local) != Some(LOCAL) {
            return Err(bad(format!("no local header at offset {local}")));
        }
        let (lname, lextra) = (u16_at(b, local + 26).unwrap_or(0), u16_at(b, local + 28).unwrap_or(0));
        let start = local + 30 + lname + lextra;
        let data = b
            .get(start..start.saturating_add(size))
            .ok_or_else(|| bad(format!("{size} bytes at offset {start} run past the end of the file")))?;
        let actual = crc32fast::hash(data);
        if actual != crc {
            return Err(bad(format!("CRC-32 mismatch (stored 0x{crc:08x}, computed 0x{actual:08x}): damaged")));
        }
        out.insert(name, data);
        at += 46 + name_len + extra_len + comment_len;
    }
    Ok(out)
}

/// The pickle values the tensor archive uses.
#[derive(Debug, Clone, PartialEq)]
enum Value {
    None,
    Bool(bool),
    Int(i64),
    Str(String),
    Tuple(Vec<Value>),
    List(Vec<Value>),
    Dict(Vec<(Value, Value)>),
    /// A global reference, "module.name".
    Global(String),
    /// A persistent storage reference ('storage', TYPE, key, location, numel).
    Storage {
        dtype: Dtype,
        key: String,
        numel: usize,
    },
    /// A call of a global on arguments (REDUCE), kept unevaluated.
    Call {
        func: String,
        args: Box<Value>,
    },
    /// An object of a class (NEWOBJ) with its state (BUILD).
    Object {
        class: String,
        state: Box<Value>,
    },
}

impl Value {
    fn kind(&self) -> String {
        match self {
            Value::None => "None".into(),
            Value::Bool(_) => "a bool".into(),
            Value::Int(_) => "an int".into(),
            Value::Str(_) => "a string".into(),
            Value::Tuple(_) => "a tuple".into(),
            Value::List(_) => "a list".into(),
            Value::Dict(_) => "a dict".into(),
            Value::Global(g) => format!("the global {g}"),
            Value::Storage { .. } => "a storage".into(),
            Value::Call { func, .. } => format!("a call of {func}"),
            Value::Object { class, .. } => format!("an object of {class}"),
        }
    }
}

/// A pickle machine for the opcodes of protocol 2 that libtorch emits.
struct Unpickler<'a> {
    b: &'a [u8],
    at: usize,
    stack: Vec<Value>,
    marks: Vec<usize>,
    memo: HashMap<u32, Value>,
}

impl<'a> Unpickler<'a> {
    fn new(b: &'a [u8]) -> Self {
        Self { b, at: 0, stack: Vec::new(), marks: Vec::new(), memo: HashMap::new() }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let s = self.b.get(self.at..self.at.saturating_add(n)).ok_or("data.pkl ends inside an opcode")?;
        self.at += n;
        Ok(s)
    }
    fn uint(&mut self, n: usize) -> Result<u64, String> {
        Ok(self.take(n)?.iter().rev().fold(0u64, |acc, &x| (acc << 8) | x as u64))
    }
    fn line(&mut self) -> Result<String, String> {
        let rest = &self.b[self.at..];
        let end = rest.iter().position(|&c| c == b'\n').ok_or("data.pkl ends inside a GLOBAL")?;
        self.at += end + 1;
        String::from_utf8(rest[..end].to_vec()).map_err(|_| "a GLOBAL name is not UTF-8".to_string())
    }
    fn pop(&mut self) -> Result<Value, String> {
        self.stack.pop().ok_or_else(|| "data.pkl pops an empty stack".to_string())
    }
    fn pop_mark(&mut self) -> Result<Vec<Value>, String> {
        let m = self.marks.pop().ok_or("data.pkl uses a MARK it never set")?;
        if m > self.stack.len() {
            return Err("data.pkl's MARK lies above the stack".into());
        }
        Ok(self.stack.split_off(m))
    }
    fn top(&mut self) -> Result<&mut Value, String> {
        self.stack.last_mut().ok_or_else(|| "data.pkl works on an empty stack".to_string())
    }

    fn run(mut self) -> Result<Value, String> {
        loop {
            let op = self.take(1)?[0];
            match op {
                0x80 => {
                    let v = self.take(1)?[0];
                    if v > 2 {
                        return Err(format!("pickle protocol {v}; libtorch writes protocol 2"));
                    }
                }
                b'.' => return self.pop(),
                b'(' => self.marks.push(self.stack.len()),
                b'N' => self.stack.push(Value::None),
                0x88 => self.stack.push(Value::Bool(true)),
                0x89 => self.stack.push(Value::Bool(false)),
                b'K' => {
                    let v = self.uint(1)? as i64;
                    self.stack.push(Value::Int(v));
                }
                b'M' => {
                    let v = self.uint(2)? as i64;
                    self.stack.push(Value::Int(v));
                }
                b'J' => {
                    let v = self.uint(4)? as u32 as i32 as i64;
                    self.stack.push(Value::Int(v));
                }
                0x8a => {
                    // LONG1: n little-endian two's-complement bytes.
                    let n = self.take(1)?[0] as usize;
                    if n > 8 {
                        return Err(format!("a {n}-byte integer"));
                    }
                    let bytes = self.take(n)?;
                    let mut v = bytes.iter().rev().fold(0i64, |acc, &x| (acc << 8) | x as i64);
                    if n > 0 && n < 8 && bytes[n - 1] & 0x80 != 0 {
                        v -= 1i64 << (8 * n);
                    }
                    self.stack.push(Value::Int(v));
                }
                b'X' => {
                    let n = self.uint(4)? as usize;
                    let s = self.take(n)?;
                    let s = String::from_utf8(s.to_vec()).map_err(|_| "a string is not UTF-8".to_string())?;
                    self.stack.push(Value::Str(s));
                }
                b'c' => {
                    let module = self.line()?;
                    let name = self.line()?;
                    self.stack.push(Value::Global(format!("{module}.{name}")));
                }
                b')' => self.stack.push(Value::Tuple(Vec::new())),
                b']' => self.stack.push(Value::List(Vec::new())),
                b'}' => self.stack.push(Value::Dict(Vec::new())),
                b't' => {
                    let items = self.pop_mark()?;
                    self.stack.push(Value::Tuple(items));
                }
                0x85..=0x87 => {
                    let n = (op - 0x84) as usize;
                    if self.stack.len() < n {
                        return Err("data.pkl builds a tuple from an empty stack".into());
                    }
                    let items = self.stack.split_off(self.stack.len() - n);
                    self.stack.push(Value::Tuple(items));
                }
                b'q' | b'r' => {
                    let k = self.uint(if op == b'q' { 1 } else { 4 })? as u32;
                    let v = self.top()?.clone();
                    self.memo.insert(k, v);
                }
                b'h' | b'j' => {
                    let k = self.uint(if op == b'h' { 1 } else { 4 })? as u32;
                    let v = self.memo.get(&k).cloned().ok_or_else(|| format!("memo {k} read before written"))?;
                    self.stack.push(v);
                }
                b'a' => {
                    let v = self.pop()?;
                    match self.top()? {
                        Value::List(l) => l.push(v),
                        other => return Err(format!("APPEND to {}", other.kind())),
                    }
                }
                b'e' => {
                    let items = self.pop_mark()?;
                    match self.top()? {
                        Value::List(l) => l.extend(items),
                        other => return Err(format!("APPENDS to {}", other.kind())),
                    }
                }
                b's' | b'u' => {
                    let items = if op == b's' {
                        let v = self.pop()?;
                        let k = self.pop()?;
                        vec![k, v]
                    } else {
                        self.pop_mark()?
                    };
                    if items.len() % 2 != 0 {
                        return Err("SETITEMS with an odd number of values".into());
                    }
                    let Value::Dict(d) = self.top()? else { return Err("SETITEMS on a non-dict".into()) };
                    let mut it = items.into_iter();
                    while let (Some(k), Some(v)) = (it.next(), it.next()) {
                        d.push((k, v));
                    }
                }
                b'Q' => {
                    let pid = self.pop()?;
                    self.stack.push(storage_of(pid)?);
                }
                0x81 => {
                    let _args = self.pop()?;
                    match self.pop()? {
                        Value::Global(class) => self.stack.push(Value::Object { class, state: Box::new(Value::None) }),
                        other => return Err(format!("NEWOBJ of {}", other.kind())),
                    }
                }
                b'R' => {
                    let args = self.pop()?;
                    let func = match self.pop()? {
                        Value::Global(g) => g,
                        other => return Err(format!("REDUCE of {}", other.kind())),
                    };
                    // An empty OrderedDict (a tensor's hooks) is a plain dict.
                    let v = if func == "collections.OrderedDict" {
                        Value::Dict(Vec::new())
                    } else {
                        Value::Call { func, args: Box::new(args) }
                    };
                    self.stack.push(v);
                }
                b'b' => {
                    let state = self.pop()?;
                    match self.top()? {
                        Value::Object { state: s, .. } => **s = state,
                        other => return Err(format!("BUILD on {}", other.kind())),
                    }
                }
                other => return Err(format!("pickle opcode 0x{other:02x} at byte {} is not supported", self.at - 1)),
            }
        }
    }
}

/// The storage a persistent id ('storage', TYPE, key, location, numel) names.
fn storage_of(pid: Value) -> Result<Value, String> {
    let Value::Tuple(items) = pid else { return Err(format!("a persistent id is {}", pid.kind())) };
    match &items[..] {
        [Value::Str(tag), Value::Global(ty), Value::Str(key), Value::Str(_location), Value::Int(numel)]
            if tag == "storage" && *numel >= 0 =>
        {
            let short = ty.rsplit('.').next().unwrap_or(ty);
            let dtype = Dtype::from_storage(short).ok_or_else(|| format!("storage type {ty} is not supported"))?;
            Ok(Value::Storage { dtype, key: key.clone(), numel: *numel as usize })
        }
        _ => Err(format!("a persistent id of {} items is not a storage reference", items.len())),
    }
}
