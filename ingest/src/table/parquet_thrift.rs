//! A walk over the Thrift compact protocol (`thrift-compact-protocol.md`) that checks what a
//! decoder would allocate, without building anything: the structure under the Parquet footer
//! and page-header checks ([`super::parquet_footer`], [`super::parquet_pages`]).
//!
//! A struct's shape lists the fields its decoder reads, by id, with the type the format gives
//! each. Such a field must carry that type (decoders read a field by its id, not by the type
//! its bytes announce), and a list's elements theirs; a field the shape does not list is
//! stepped over by the type its bytes announce, as the decoder skips it, and types the decoder
//! cannot skip (set, map, UUID, a list of booleans) are refused. Every list count must be at
//! most the bytes that remain (each element takes at least one byte), every binary length too,
//! and nesting is bounded. The integers of known fields are reported to a [`Record`].

/// Nesting deeper than this is refused (Parquet's structs nest a few levels; a corrupted
/// file could nest without end).
const MAX_DEPTH: usize = 64;

/// The error of a value cut short by the end of the bytes.
pub(super) const ENDS_INSIDE: &str = "the bytes end inside a value";

/// The Thrift compact protocol's type codes (`thrift-compact-protocol.md`).
pub(super) mod code {
    pub const BOOL_TRUE: u8 = 1;
    pub const BOOL_FALSE: u8 = 2;
    pub const BYTE: u8 = 3;
    pub const I16: u8 = 4;
    pub const I32: u8 = 5;
    pub const I64: u8 = 6;
    pub const DOUBLE: u8 = 7;
    pub const BINARY: u8 = 8;
    pub const LIST: u8 = 9;
    pub const SET: u8 = 10;
    pub const MAP: u8 = 11;
    pub const STRUCT: u8 = 12;
    pub const UUID: u8 = 13;

    /// The name of a type code, for messages.
    pub fn name(c: u8) -> &'static str {
        match c {
            BOOL_TRUE | BOOL_FALSE => "bool",
            BYTE => "byte",
            I16 => "i16",
            I32 => "i32",
            I64 => "i64",
            DOUBLE => "double",
            BINARY => "binary",
            LIST => "list",
            SET => "set",
            MAP => "map",
            STRUCT => "struct",
            UUID => "uuid",
            _ => "no type",
        }
    }
}

/// The type the format gives a field.
#[derive(Clone, Copy)]
pub(super) enum Ty {
    Bool,
    Byte,
    I16,
    I32,
    I64,
    Binary,
    List(&'static Ty),
    Struct(&'static Shape),
}

impl Ty {
    /// Whether a field or list element announced with type code `c` has this type.
    fn matches(self, c: u8) -> bool {
        match self {
            Ty::Bool => c == code::BOOL_TRUE || c == code::BOOL_FALSE,
            Ty::Byte => c == code::BYTE,
            Ty::I16 => c == code::I16,
            Ty::I32 => c == code::I32,
            Ty::I64 => c == code::I64,
            Ty::Binary => c == code::BINARY,
            Ty::List(_) => c == code::LIST,
            Ty::Struct(_) => c == code::STRUCT,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Ty::Bool => "bool",
            Ty::Byte => "byte",
            Ty::I16 => "i16",
            Ty::I32 => "i32",
            Ty::I64 => "i64",
            Ty::Binary => "binary",
            Ty::List(_) => "list",
            Ty::Struct(_) => "struct",
        }
    }
}

/// A struct of the format: the fields the decoder reads, by id.
pub(super) struct Shape {
    pub name: &'static str,
    pub fields: &'static [(i16, &'static str, Ty)],
}

impl Shape {
    fn field(&self, id: i16) -> Option<(&'static str, Ty)> {
        self.fields
            .iter()
            .find(|(i, ..)| *i == id)
            .map(|&(_, name, ty)| (name, ty))
    }
}

/// What a walk reports of the values it passes: the structs it enters and the integers of the
/// fields it knows.
pub(super) trait Record {
    /// A struct of `shape` begins.
    fn start(&mut self, shape: &Shape) {
        let _ = shape;
    }

    /// Integer field `id` of a struct of `shape` holds `value`.
    fn int(&mut self, shape: &Shape, id: i16, value: i64) -> Result<(), String> {
        let _ = (shape, id, value);
        Ok(())
    }
}

/// A walk over Thrift compact-protocol bytes that decodes nothing but what it reports to `R`.
pub(super) struct Walk<'a, R> {
    bytes: &'a [u8],
    at: usize,
    pub record: R,
}

impl<'a, R: Record> Walk<'a, R> {
    pub fn new(bytes: &'a [u8], record: R) -> Self {
        Walk {
            bytes,
            at: 0,
            record,
        }
    }

    /// Bytes read so far.
    pub fn at(&self) -> usize {
        self.at
    }

    fn left(&self) -> usize {
        self.bytes.len() - self.at
    }

    fn byte(&mut self) -> Result<u8, String> {
        let b = *self.bytes.get(self.at).ok_or(ENDS_INSIDE)?;
        self.at += 1;
        Ok(b)
    }

    fn skip(&mut self, n: usize) -> Result<(), String> {
        if n > self.left() {
            return Err(format!(
                "a value of {n} bytes at byte {} with {} left",
                self.at,
                self.left()
            ));
        }
        self.at += n;
        Ok(())
    }

    fn varint(&mut self) -> Result<u64, String> {
        let mut v = 0u64;
        for shift in (0..70).step_by(7) {
            let b = self.byte()?;
            if shift < 64 {
                v |= u64::from(b & 0x7f) << shift;
            }
            if b & 0x80 == 0 {
                return Ok(v);
            }
        }
        Err(format!("an over-long varint at byte {}", self.at))
    }

    /// A zigzag-encoded integer, as the decoder reads it.
    fn zigzag(&mut self) -> Result<i64, String> {
        let v = self.varint()?;
        Ok((v >> 1) as i64 ^ -((v & 1) as i64))
    }

    /// A count of elements of at least `min_bytes` bytes each, checked against what remains.
    fn count(&mut self, n: u64, min_bytes: usize, what: &str) -> Result<usize, String> {
        let room = (self.left() / min_bytes) as u64;
        if n > room {
            return Err(format!(
                "a {what} of {n} elements at byte {} with {} bytes left",
                self.at,
                self.left()
            ));
        }
        Ok(n as usize)
    }

    fn binary(&mut self) -> Result<(), String> {
        let n = self.varint()?;
        let n = self.count(n, 1, "binary")?;
        self.skip(n)
    }

    /// A list's header: the element type code and the count (checked).
    fn list_header(&mut self) -> Result<(u8, usize), String> {
        let head = self.byte()?;
        let (short, elem) = (head >> 4, head & 0x0f);
        let n = if short == 15 {
            self.varint()?
        } else {
            u64::from(short)
        };
        Ok((elem, self.count(n, 1, "list")?))
    }

    /// A struct's fields up to its stop byte: each field's id (a delta from the previous one
    /// or, after a zero delta, a zigzag `i16`) and type code are passed to `field`.
    fn fields(
        &mut self,
        depth: usize,
        mut field: impl FnMut(&mut Self, i16, u8, usize) -> Result<(), String>,
    ) -> Result<(), String> {
        let mut last = 0i16;
        loop {
            let head = self.byte()?;
            let (delta, c) = (head >> 4, head & 0x0f);
            if c == 0 {
                return Ok(());
            }
            let id = if delta == 0 {
                self.zigzag()? as i16
            } else {
                last.checked_add(i16::from(delta))
                    .ok_or_else(|| format!("a field id beyond {} at byte {}", i16::MAX, self.at))?
            };
            field(self, id, c, depth + 1)?;
            last = id;
        }
    }

    /// A value of the type the format gives it.
    pub fn known(&mut self, ty: Ty, depth: usize) -> Result<(), String> {
        if depth > MAX_DEPTH {
            return Err(format!("the struct nests deeper than {MAX_DEPTH} levels"));
        }
        match ty {
            // A boolean field carries its value in its type code.
            Ty::Bool => Ok(()),
            Ty::Byte => self.skip(1),
            Ty::I16 | Ty::I32 | Ty::I64 => self.varint().map(|_| ()),
            Ty::Binary => self.binary(),
            Ty::List(elem) => {
                let (c, n) = self.list_header()?;
                if n > 0 && !elem.matches(c) {
                    return Err(format!(
                        "a list of elements of type {} at byte {}; the format's \
                         elements are of type {}",
                        code::name(c),
                        self.at,
                        elem.name()
                    ));
                }
                (0..n).try_for_each(|_| self.known(*elem, depth + 1))
            }
            Ty::Struct(shape) => {
                self.record.start(shape);
                self.fields(depth, |w, id, c, depth| match shape.field(id) {
                    None => w.unknown(c, depth),
                    Some((name, ty)) if !ty.matches(c) => Err(format!(
                        "field {}.{name} (id {id}) at byte {} has type {}; the \
                         format gives it type {}",
                        shape.name,
                        w.at,
                        code::name(c),
                        ty.name()
                    )),
                    Some((_, Ty::I16 | Ty::I32 | Ty::I64)) => {
                        let v = w.zigzag()?;
                        w.record.int(shape, id, v)
                    }
                    Some((_, ty)) => w.known(ty, depth),
                })
            }
        }
    }

    /// A field the decoder does not read, stepped over by the type code its bytes announce.
    fn unknown(&mut self, c: u8, depth: usize) -> Result<(), String> {
        if depth > MAX_DEPTH {
            return Err(format!("the struct nests deeper than {MAX_DEPTH} levels"));
        }
        match c {
            code::BOOL_TRUE | code::BOOL_FALSE => Ok(()),
            code::BYTE => self.skip(1),
            code::I16 | code::I32 | code::I64 => self.varint().map(|_| ()),
            code::DOUBLE => self.skip(8),
            code::BINARY => self.binary(),
            code::STRUCT => self.fields(depth, |w, _, c, depth| w.unknown(c, depth)),
            code::LIST => {
                let (elem, n) = self.list_header()?;
                // The decoder steps over a boolean list element without reading its byte.
                if n > 0 && matches!(elem, code::BOOL_TRUE | code::BOOL_FALSE) {
                    return Err(format!(
                        "a list of booleans at byte {}, which the reader cannot skip",
                        self.at
                    ));
                }
                (0..n).try_for_each(|_| self.unknown(elem, depth + 1))
            }
            code::SET | code::MAP | code::UUID => Err(format!(
                "a {} at byte {}, which the Parquet format does not use",
                code::name(c),
                self.at
            )),
            other => Err(format!(
                "type code {other} at byte {} is not a Thrift type",
                self.at
            )),
        }
    }
}
