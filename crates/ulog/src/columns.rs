//! Every field of a topic decoded into typed columns, one vector per field in the field's own
//! type (what pyulog's `ULog` holds as NumPy arrays).
//!
//! Samples are decoded in blocks of rows, column by column inside a block: the inner loop is one
//! field at one offset over a few hundred rows (no dispatch per value, no allocation), and the
//! rows of a block stay in cache while each of their fields is read.

use super::types::{BaseType, Value};

/// One field of every sample, in the field's type. Bools and chars keep the byte as logged
/// (see [`Value::Bool`]). Two columns are equal when they hold the same bits, as [`Value`]s are
/// (a NaN equals itself, `-0.0` differs from `0.0`).
#[derive(Debug, Clone)]
pub enum Column {
    /// `int8_t`
    Int8(Vec<i8>),
    /// `uint8_t`
    UInt8(Vec<u8>),
    /// `int16_t`
    Int16(Vec<i16>),
    /// `uint16_t`
    UInt16(Vec<u16>),
    /// `int32_t`
    Int32(Vec<i32>),
    /// `uint32_t`
    UInt32(Vec<u32>),
    /// `int64_t`
    Int64(Vec<i64>),
    /// `uint64_t`
    UInt64(Vec<u64>),
    /// `float`
    Float(Vec<f32>),
    /// `double`
    Double(Vec<f64>),
    /// `bool`, the byte as logged.
    Bool(Vec<u8>),
    /// `char`
    Char(Vec<u8>),
}

/// A fixed-size little-endian value.
trait Le<const N: usize>: Sized {
    fn from_le(b: [u8; N]) -> Self;
}

macro_rules! le {
    ($($t:ty => $n:literal),*) => {$(
        impl Le<$n> for $t {
            #[inline(always)]
            fn from_le(b: [u8; $n]) -> Self {
                <$t>::from_le_bytes(b)
            }
        }
    )*};
}
le!(i8 => 1, u8 => 1, i16 => 2, u16 => 2, i32 => 4, u32 => 4, i64 => 8, u64 => 8, f32 => 4, f64 => 8);

/// Field at byte `at` of each row of `rows` (each `size` bytes, contiguous) appended to `out`.
#[inline]
fn from_packed<T: Le<N> + Default, const N: usize>(
    out: &mut Vec<T>,
    rows: &[u8],
    size: usize,
    at: usize,
) {
    if size == 0 {
        return;
    }
    let end = at + N;
    out.extend(rows.chunks_exact(size).map(|r| {
        // A field lies inside its row (the layout says so), so this is never the default.
        r.get(at..end)
            .and_then(|b| <[u8; N]>::try_from(b).ok())
            .map_or_else(T::default, T::from_le)
    }));
}

/// Field at byte `at` of the rows starting at `offsets` in `data` appended to `out`.
#[inline]
fn from_offsets<T: Le<N> + Default, const N: usize>(
    out: &mut Vec<T>,
    data: &[u8],
    offsets: &[usize],
    at: usize,
) {
    out.extend(offsets.iter().map(|&o| {
        data.get(o + at..o + at + N)
            .and_then(|b| <[u8; N]>::try_from(b).ok())
            .map_or_else(T::default, T::from_le)
    }));
}

/// Where a block of rows is.
#[derive(Clone, Copy)]
pub(crate) enum Block<'b> {
    /// Contiguous rows of `size` bytes.
    Packed { rows: &'b [u8], size: usize },
    /// Rows at these offsets of `data`.
    Scattered {
        data: &'b [u8],
        offsets: &'b [usize],
    },
}

macro_rules! each_column {
    ($col:expr, $v:ident => $e:expr) => {
        match $col {
            Column::Int8($v) => $e,
            Column::UInt8($v) => $e,
            Column::Int16($v) => $e,
            Column::UInt16($v) => $e,
            Column::Int32($v) => $e,
            Column::UInt32($v) => $e,
            Column::Int64($v) => $e,
            Column::UInt64($v) => $e,
            Column::Float($v) => $e,
            Column::Double($v) => $e,
            Column::Bool($v) => $e,
            Column::Char($v) => $e,
        }
    };
}

impl PartialEq for Column {
    fn eq(&self, o: &Self) -> bool {
        use Column::*;
        match (self, o) {
            (Int8(a), Int8(b)) => a == b,
            (UInt8(a), UInt8(b)) | (Bool(a), Bool(b)) | (Char(a), Char(b)) => a == b,
            (Int16(a), Int16(b)) => a == b,
            (UInt16(a), UInt16(b)) => a == b,
            (Int32(a), Int32(b)) => a == b,
            (UInt32(a), UInt32(b)) => a == b,
            (Int64(a), Int64(b)) => a == b,
            (UInt64(a), UInt64(b)) => a == b,
            (Float(a), Float(b)) => a
                .iter()
                .map(|x| x.to_bits())
                .eq(b.iter().map(|x| x.to_bits())),
            (Double(a), Double(b)) => a
                .iter()
                .map(|x| x.to_bits())
                .eq(b.iter().map(|x| x.to_bits())),
            _ => false,
        }
    }
}

impl Eq for Column {}

impl Column {
    /// An empty column of type `ty` with room for `n` values.
    pub fn with_capacity(ty: BaseType, n: usize) -> Column {
        match ty {
            BaseType::Int8 => Column::Int8(Vec::with_capacity(n)),
            BaseType::UInt8 => Column::UInt8(Vec::with_capacity(n)),
            BaseType::Int16 => Column::Int16(Vec::with_capacity(n)),
            BaseType::UInt16 => Column::UInt16(Vec::with_capacity(n)),
            BaseType::Int32 => Column::Int32(Vec::with_capacity(n)),
            BaseType::UInt32 => Column::UInt32(Vec::with_capacity(n)),
            BaseType::Int64 => Column::Int64(Vec::with_capacity(n)),
            BaseType::UInt64 => Column::UInt64(Vec::with_capacity(n)),
            BaseType::Float => Column::Float(Vec::with_capacity(n)),
            BaseType::Double => Column::Double(Vec::with_capacity(n)),
            BaseType::Bool => Column::Bool(Vec::with_capacity(n)),
            BaseType::Char => Column::Char(Vec::with_capacity(n)),
        }
    }

    /// The field type.
    pub fn ty(&self) -> BaseType {
        match self {
            Column::Int8(_) => BaseType::Int8,
            Column::UInt8(_) => BaseType::UInt8,
            Column::Int16(_) => BaseType::Int16,
            Column::UInt16(_) => BaseType::UInt16,
            Column::Int32(_) => BaseType::Int32,
            Column::UInt32(_) => BaseType::UInt32,
            Column::Int64(_) => BaseType::Int64,
            Column::UInt64(_) => BaseType::UInt64,
            Column::Float(_) => BaseType::Float,
            Column::Double(_) => BaseType::Double,
            Column::Bool(_) => BaseType::Bool,
            Column::Char(_) => BaseType::Char,
        }
    }

    /// Number of values.
    pub fn len(&self) -> usize {
        each_column!(self, v => v.len())
    }

    /// No values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Value `i`, as [`Layout::value`](crate::Layout::value) decodes it from the sample.
    pub fn value(&self, i: usize) -> Option<Value> {
        Some(match self {
            Column::Int8(v) => Value::Int(*v.get(i)? as i64),
            Column::UInt8(v) => Value::UInt(*v.get(i)? as u64),
            Column::Int16(v) => Value::Int(*v.get(i)? as i64),
            Column::UInt16(v) => Value::UInt(*v.get(i)? as u64),
            Column::Int32(v) => Value::Int(*v.get(i)? as i64),
            Column::UInt32(v) => Value::UInt(*v.get(i)? as u64),
            Column::Int64(v) => Value::Int(*v.get(i)?),
            Column::UInt64(v) => Value::UInt(*v.get(i)?),
            Column::Float(v) => Value::F32(*v.get(i)?),
            Column::Double(v) => Value::F64(*v.get(i)?),
            Column::Bool(v) => Value::Bool(*v.get(i)?),
            Column::Char(v) => Value::Char(*v.get(i)?),
        })
    }

    /// Appends the field at byte `at` of every row of `block`.
    #[inline]
    pub(crate) fn extend_from(&mut self, block: Block<'_>, at: usize) {
        match block {
            Block::Packed { rows, size } => {
                each_column!(self, v => from_packed(v, rows, size, at))
            }
            Block::Scattered { data, offsets } => {
                each_column!(self, v => from_offsets(v, data, offsets, at))
            }
        }
    }
}
