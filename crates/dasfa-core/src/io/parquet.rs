//! Parquet tables (the sweep's `cases/` and `arrays/` parts, docs/sweep.md):
//! written and read with the `parquet` crate's low-level column API, without
//! its arrow layer (which would add a dozen heavy crates to the build).
//! Files are uncompressed, plain-encoded (no dictionary, no statistics), one
//! row group each, and written atomically.
//!
//! Column types: `int64`, `int32`, `double`, UTF-8 strings, and lists of
//! doubles (the standard three-level `LIST` of required `element`s, what
//! pyarrow writes and reads as `list<double>`).

use std::path::Path;
use std::sync::Arc;

use parquet::basic::{LogicalType, Repetition, Type as PhysicalType};
use parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int32Type, Int64Type};
use parquet::file::properties::{EnabledStatistics, WriterProperties};
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::record::Field;
use parquet::schema::types::Type;

use crate::error::{Error, Result};

/// One column of a table to write: its name and values (one per row).
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// 64-bit integers.
    Int64(String, Vec<i64>),
    /// 32-bit integers.
    Int32(String, Vec<i32>),
    /// Doubles (NaN allowed).
    Double(String, Vec<f64>),
    /// UTF-8 strings.
    Text(String, Vec<String>),
    /// A list of doubles per row.
    DoubleList(String, Vec<Vec<f64>>),
}

impl Column {
    /// The column name.
    pub fn name(&self) -> &str {
        match self {
            Column::Int64(n, _)
            | Column::Int32(n, _)
            | Column::Double(n, _)
            | Column::Text(n, _)
            | Column::DoubleList(n, _) => n,
        }
    }

    fn len(&self) -> usize {
        match self {
            Column::Int64(_, v) => v.len(),
            Column::Int32(_, v) => v.len(),
            Column::Double(_, v) => v.len(),
            Column::Text(_, v) => v.len(),
            Column::DoubleList(_, v) => v.len(),
        }
    }

    fn schema(&self) -> parquet::errors::Result<Type> {
        let prim =
            |t| Type::primitive_type_builder(self.name(), t).with_repetition(Repetition::REQUIRED);
        match self {
            Column::Int64(..) => prim(PhysicalType::INT64).build(),
            Column::Int32(..) => prim(PhysicalType::INT32).build(),
            Column::Double(..) => prim(PhysicalType::DOUBLE).build(),
            Column::Text(..) => prim(PhysicalType::BYTE_ARRAY)
                .with_logical_type(Some(LogicalType::String))
                .build(),
            Column::DoubleList(..) => {
                let element = Type::primitive_type_builder("element", PhysicalType::DOUBLE)
                    .with_repetition(Repetition::REQUIRED)
                    .build()?;
                let list = Type::group_type_builder("list")
                    .with_repetition(Repetition::REPEATED)
                    .with_fields(vec![Arc::new(element)])
                    .build()?;
                Type::group_type_builder(self.name())
                    .with_repetition(Repetition::REQUIRED)
                    .with_logical_type(Some(LogicalType::List))
                    .with_fields(vec![Arc::new(list)])
                    .build()
            }
        }
    }
}

/// The bytes of a Parquet file holding `columns` (all of one length).
pub fn table_bytes(columns: &[Column]) -> std::result::Result<Vec<u8>, String> {
    let n = columns.first().map_or(0, Column::len);
    if let Some(c) = columns.iter().find(|c| c.len() != n) {
        return Err(format!(
            "column `{}` has {} rows, expected {n}",
            c.name(),
            c.len()
        ));
    }
    let e = |e: parquet::errors::ParquetError| e.to_string();
    let fields = columns
        .iter()
        .map(|c| c.schema().map(Arc::new))
        .collect::<parquet::errors::Result<Vec<_>>>()
        .map_err(e)?;
    let schema = Type::group_type_builder("schema")
        .with_fields(fields)
        .build()
        .map_err(e)?;
    // plain encoding, no statistics: the values are results (doubles that
    // rarely repeat), where the dictionary encoder's hashing cost about a
    // fifth of a small sweep case and saved nothing
    let props = WriterProperties::builder()
        .set_created_by(format!("dasfa {}", env!("CARGO_PKG_VERSION")))
        .set_dictionary_enabled(false)
        .set_statistics_enabled(EnabledStatistics::None)
        .build();
    let values: usize = columns
        .iter()
        .map(|c| match c {
            Column::DoubleList(_, r) => r.iter().map(|v| 10 * v.len() + 2).sum(),
            Column::Text(_, v) => v.iter().map(|s| s.len() + 4).sum(),
            _ => 8 * c.len(),
        })
        .sum();
    let mut buf = Vec::with_capacity(values + 4096);
    let mut w =
        SerializedFileWriter::new(&mut buf, Arc::new(schema), Arc::new(props)).map_err(e)?;
    let mut rg = w.next_row_group().map_err(e)?;
    for c in columns {
        let mut cw = rg
            .next_column()
            .map_err(e)?
            .ok_or_else(|| format!("no column writer for `{}`", c.name()))?;
        match c {
            Column::Int64(_, v) => {
                cw.typed::<Int64Type>()
                    .write_batch(v, None, None)
                    .map_err(e)?;
            }
            Column::Int32(_, v) => {
                cw.typed::<Int32Type>()
                    .write_batch(v, None, None)
                    .map_err(e)?;
            }
            Column::Double(_, v) => {
                cw.typed::<DoubleType>()
                    .write_batch(v, None, None)
                    .map_err(e)?;
            }
            Column::Text(_, v) => {
                let b: Vec<ByteArray> = v.iter().map(|s| ByteArray::from(s.as_str())).collect();
                cw.typed::<ByteArrayType>()
                    .write_batch(&b, None, None)
                    .map_err(e)?;
            }
            Column::DoubleList(_, rows) => {
                // definition level 1 = an element present, 0 = an empty list;
                // repetition level 0 = a new row, 1 = the same row's list.
                // One batch per row, its levels sliced from one template: no
                // copy of the values, no level vector as long as the column.
                let longest = rows.iter().map(Vec::len).max().unwrap_or(0).max(1);
                let def = vec![1i16; longest];
                let mut rep = vec![1i16; longest];
                rep[0] = 0;
                let w = cw.typed::<DoubleType>();
                for r in rows {
                    if r.is_empty() {
                        w.write_batch(&[], Some(&[0]), Some(&[0])).map_err(e)?;
                    } else {
                        let n = r.len();
                        w.write_batch(r, Some(&def[..n]), Some(&rep[..n]))
                            .map_err(e)?;
                    }
                }
            }
        }
        cw.close().map_err(e)?;
    }
    rg.close().map_err(e)?;
    w.close().map_err(e)?;
    Ok(buf)
}

/// Write `columns` to `path` atomically (temporary file, then renamed).
pub fn write_table(path: &Path, columns: &[Column]) -> Result<()> {
    let bytes = table_bytes(columns).map_err(|m| Error::invalid(path.display().to_string(), m))?;
    super::write_atomic(path, |w| w.write_all(&bytes))
}

/// One value read back.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// An integer (int32 or int64).
    Int(i64),
    /// A double.
    Double(f64),
    /// A string.
    Text(String),
    /// A list of doubles.
    List(Vec<f64>),
}

impl Value {
    /// The integer, if it is one.
    pub fn as_int(&self) -> Option<i64> {
        match self {
            Value::Int(i) => Some(*i),
            _ => None,
        }
    }

    /// The double, if it is one.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Double(x) => Some(*x),
            _ => None,
        }
    }

    /// The string, if it is one.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::Text(s) => Some(s),
            _ => None,
        }
    }
}

/// A table read back: column names and rows.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Column names, in file order.
    pub columns: Vec<String>,
    /// Rows, one value per column.
    pub rows: Vec<Vec<Value>>,
}

impl Table {
    /// The index of column `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }
}

fn parse_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::parse(path, "parquet", e.to_string())
}

/// Read the Parquet file `path` (the column types of [`Column`]).
pub fn read_table(path: &Path) -> Result<Table> {
    let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let r = SerializedFileReader::new(f).map_err(|e| parse_err(path, e))?;
    let columns: Vec<String> = r
        .metadata()
        .file_metadata()
        .schema()
        .get_fields()
        .iter()
        .map(|t| t.name().to_string())
        .collect();
    let mut rows = Vec::new();
    for row in r.get_row_iter(None).map_err(|e| parse_err(path, e))? {
        let row = row.map_err(|e| parse_err(path, e))?;
        let mut out = Vec::with_capacity(columns.len());
        for (name, f) in row.get_column_iter() {
            out.push(field_value(f).ok_or_else(|| {
                parse_err(path, format!("column `{name}`: unsupported value {f:?}"))
            })?);
        }
        rows.push(out);
    }
    Ok(Table { columns, rows })
}

fn field_value(f: &Field) -> Option<Value> {
    Some(match f {
        Field::Long(i) => Value::Int(*i),
        Field::Int(i) => Value::Int(*i as i64),
        Field::Double(x) => Value::Double(*x),
        Field::Str(s) => Value::Text(s.clone()),
        Field::ListInternal(l) => Value::List(
            l.elements()
                .iter()
                .map(|e| match e {
                    Field::Double(x) => Some(*x),
                    _ => None,
                })
                .collect::<Option<Vec<f64>>>()?,
        ),
        _ => return None,
    })
}

/// The number of rows of the Parquet file `path` (from its footer).
pub fn row_count(path: &Path) -> Result<u64> {
    let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let r = SerializedFileReader::new(f).map_err(|e| parse_err(path, e))?;
    Ok(r.metadata().file_metadata().num_rows().max(0) as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_column_type_reads_back() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("t.parquet");
        let cols = vec![
            Column::Int64("case".into(), vec![3, 1, 2]),
            Column::Int32("i.a".into(), vec![0, -1, 7]),
            Column::Double("x".into(), vec![0.5, f64::NAN, -1e300]),
            Column::Text(
                "status".into(),
                vec!["ok".into(), "é failed".into(), String::new()],
            ),
            Column::DoubleList("values".into(), vec![vec![1.0, 2.0], vec![], vec![3.0]]),
        ];
        write_table(&p, &cols).unwrap();
        assert_eq!(row_count(&p).unwrap(), 3);
        let t = read_table(&p).unwrap();
        assert_eq!(t.columns, ["case", "i.a", "x", "status", "values"]);
        assert_eq!(t.rows[0][0], Value::Int(3));
        assert_eq!(t.rows[2][1], Value::Int(7));
        assert!(t.rows[1][2].as_f64().unwrap().is_nan());
        assert_eq!(t.rows[2][2], Value::Double(-1e300));
        assert_eq!(t.rows[1][3], Value::Text("é failed".into()));
        assert_eq!(t.rows[0][4], Value::List(vec![1.0, 2.0]));
        assert_eq!(t.rows[1][4], Value::List(vec![]));
        assert_eq!(t.rows[2][4], Value::List(vec![3.0]));
        let bad = table_bytes(&[
            Column::Int64("a".into(), vec![1]),
            Column::Int64("b".into(), vec![]),
        ]);
        assert!(bad.unwrap_err().contains("`b` has 0 rows"));
    }
}
