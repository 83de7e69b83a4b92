//! `results.parquet`: the columns of `results.csv`, typed, in one Parquet row group per
//! streamed chunk (Snappy-compressed, dictionary-encoded where that pays), so that a 1e8-row
//! study is a compact file that pandas (`read_parquet`) and polars load directly.
//!
//! Column names are those of `results.csv` (units in the names, SI values): `point` (INT64),
//! every number (DOUBLE), the plugin's columns (UTF-8 text or INT64) and `feasible` (BOOLEAN).

use std::io::Write;
use std::path::Path;
use std::sync::Arc;

use parquet::basic::{Compression, LogicalType, Repetition, Type as Physical};
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;

use super::run::{CsvLayout, PluginPoint};
use crate::error::ModelError;
use crate::plugin::{Plugin, StudyExtension as _};

/// The output format of a study's results table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Format {
    /// `results.csv`: text, one row per point.
    #[default]
    Csv,
    /// `results.parquet`: columnar, typed and compressed.
    Parquet,
}

impl Format {
    /// The results file's name.
    pub fn file_name(self) -> &'static str {
        match self {
            Format::Csv => "results.csv",
            Format::Parquet => "results.parquet",
        }
    }
}

/// The type of a plugin column in `results.parquet`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColumnType {
    /// UTF-8 text (e.g. a shape class).
    Text,
    /// A 64-bit integer (e.g. a count).
    Int,
}

/// One plugin field of a row, typed as its [`ColumnType`].
#[derive(Debug, Clone, PartialEq)]
pub enum Field {
    /// For a [`ColumnType::Text`] column (static text, e.g. a class name, costs no allocation).
    Text(std::borrow::Cow<'static, str>),
    /// For a [`ColumnType::Int`] column.
    Int(i64),
}

/// Rows held column by column, until they are written as (part of) a row group.
#[derive(Debug, Clone, Default)]
pub struct Columns {
    point: Vec<i64>,
    numbers: Vec<Vec<f64>>,
    texts: Vec<Vec<ByteArray>>,
    ints: Vec<Vec<i64>>,
    feasible: Vec<bool>,
    /// Where each plugin column goes: its type and its index among `texts` or `ints`.
    slots: Vec<(ColumnType, usize)>,
    scratch: Vec<Field>,
}

impl Columns {
    /// Empty columns for `layout` with plugin columns of `types`.
    pub fn new(layout: &CsvLayout, types: &[ColumnType]) -> Self {
        let count = |t| types.iter().filter(|&&x| x == t).count();
        let mut next = [0, 0];
        let slots = types
            .iter()
            .map(|&t| {
                let k = usize::from(t == ColumnType::Int);
                next[k] += 1;
                (t, next[k] - 1)
            })
            .collect();
        Columns {
            numbers: vec![Vec::new(); layout.number_columns()],
            texts: vec![Vec::new(); count(ColumnType::Text)],
            ints: vec![Vec::new(); count(ColumnType::Int)],
            slots,
            ..Default::default()
        }
    }

    /// Appends the row of point `index` (as [`CsvLayout::push_row`] formats it).
    pub fn push<P: Plugin>(
        &mut self,
        layout: &CsvLayout,
        ext: &P::Study,
        index: usize,
        (vars, params, outputs): (&[f64], &[f64], &[f64]),
        point: &PluginPoint<P>,
        feasible: bool,
    ) {
        self.point.push(index as i64);
        for (column, &v) in self.numbers.iter_mut().zip(layout.numbers(vars, params, outputs)) {
            column.push(v);
        }
        self.scratch.clear();
        ext.fields(point, &mut self.scratch);
        for (&(t, k), field) in self.slots.iter().zip(self.scratch.drain(..)) {
            // A field of the wrong type is the plugin's bug; text takes anything.
            debug_assert!(
                t == ColumnType::Text || matches!(field, Field::Int(_)),
                "plugin field {field:?} in a {t:?} column"
            );
            match (t, field) {
                (ColumnType::Text, Field::Text(s)) => self.texts[k].push(text_bytes(s)),
                (ColumnType::Text, Field::Int(n)) => self.texts[k].push(ByteArray::from(n.to_string().into_bytes())),
                (ColumnType::Int, Field::Int(n)) => self.ints[k].push(n),
                (ColumnType::Int, Field::Text(_)) => self.ints[k].push(0),
            }
        }
        if layout.has_rules() {
            self.feasible.push(feasible);
        }
    }

    /// Rows held.
    pub fn len(&self) -> usize {
        self.point.len()
    }

    /// Whether no row is held.
    pub fn is_empty(&self) -> bool {
        self.point.is_empty()
    }
}

fn text_bytes(s: std::borrow::Cow<'static, str>) -> ByteArray {
    match s {
        std::borrow::Cow::Borrowed(b) => ByteArray::from(bytes::Bytes::from_static(b.as_bytes())),
        std::borrow::Cow::Owned(o) => ByteArray::from(o.into_bytes()),
    }
}

/// A `results.parquet` being written, one row group at a time.
pub struct ParquetRows<W: Write + Send> {
    writer: SerializedFileWriter<W>,
}

impl<W: Write + Send> std::fmt::Debug for ParquetRows<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ParquetRows")
    }
}

/// A Parquet error as an I/O error on `path`.
pub fn parquet_error(path: &Path) -> impl Fn(parquet::errors::ParquetError) -> ModelError + '_ {
    move |e| ModelError::Io { path: path.to_path_buf(), source: std::io::Error::other(e.to_string()) }
}

impl<W: Write + Send> ParquetRows<W> {
    /// Starts the file: the schema of `layout`'s columns, plugin columns of `types`.
    pub fn new(out: W, layout: &CsvLayout, types: &[ColumnType], label: &Path) -> Result<Self, ModelError> {
        let err = parquet_error(label);
        let numbers = layout.number_columns();
        let mut fields = Vec::with_capacity(layout.header.len());
        for (j, name) in layout.header.iter().enumerate() {
            let (physical, logical) = match j {
                0 => (Physical::INT64, None),
                j if j <= numbers => (Physical::DOUBLE, None),
                j if j <= numbers + types.len() => match types[j - numbers - 1] {
                    ColumnType::Text => (Physical::BYTE_ARRAY, Some(LogicalType::String)),
                    ColumnType::Int => (Physical::INT64, None),
                },
                _ => (Physical::BOOLEAN, None),
            };
            let field = Type::primitive_type_builder(name, physical)
                .with_repetition(Repetition::REQUIRED)
                .with_logical_type(logical)
                .build()
                .map_err(&err)?;
            fields.push(Arc::new(field));
        }
        let schema = Type::group_type_builder("results").with_fields(fields).build().map_err(&err)?;
        let props = WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .set_created_by(format!("follicle-fem {}", env!("CARGO_PKG_VERSION")))
            .build();
        let writer = SerializedFileWriter::new(out, Arc::new(schema), Arc::new(props)).map_err(&err)?;
        Ok(ParquetRows { writer })
    }

    /// Writes `blocks`, in order, as one row group (nothing when they hold no row).
    pub fn write_group<'c>(
        &mut self,
        blocks: impl Iterator<Item = &'c Columns> + Clone,
        label: &Path,
    ) -> Result<(), ModelError> {
        let err = parquet_error(label);
        if blocks.clone().all(Columns::is_empty) {
            return Ok(());
        }
        let mut group = self.writer.next_row_group().map_err(&err)?;
        let first = blocks.clone().next().expect("at least one non-empty block");
        let (numbers, texts, ints) = (first.numbers.len(), first.texts.len(), first.ints.len());
        let mut column = 0;
        while let Some(mut c) = group.next_column().map_err(&err)? {
            for b in blocks.clone() {
                // The columns come in schema order: point, numbers, plugin columns, feasible.
                match column {
                    0 => c.typed::<Int64Type>().write_batch(&b.point, None, None),
                    j if j <= numbers => c.typed::<DoubleType>().write_batch(&b.numbers[j - 1], None, None),
                    j if j <= numbers + texts + ints => match b.slots[j - numbers - 1] {
                        (ColumnType::Text, k) => c.typed::<ByteArrayType>().write_batch(&b.texts[k], None, None),
                        (ColumnType::Int, k) => c.typed::<Int64Type>().write_batch(&b.ints[k], None, None),
                    },
                    _ => c.typed::<BoolType>().write_batch(&b.feasible, None, None),
                }
                .map_err(&err)?;
            }
            c.close().map_err(&err)?;
            column += 1;
        }
        group.close().map_err(&err)?;
        Ok(())
    }

    /// Writes the footer; the file is complete.
    pub fn finish(mut self, label: &Path) -> Result<(), ModelError> {
        self.writer.finish().map_err(parquet_error(label))?;
        Ok(())
    }
}

/// A shard's `results.parquet` for [`merge_parquet`]: the file, its first grid point and the
/// folder that names it in errors.
pub type ParquetShard<'a> = (std::fs::File, usize, &'a Path);

/// Joins shards' `results.parquet` files (in grid order) into `out`, copying their row groups
/// without decoding them. Each shard must have the first shard's schema and, in its `point`
/// column, exactly the grid points `start..start + rows` in order (read and checked; 8 bytes a
/// row). Returns the rows written.
pub fn merge_parquet<W: Write + Send>(
    shards: Vec<ParquetShard<'_>>,
    expected_rows: &[usize],
    out: W,
    label: &Path,
) -> Result<usize, ModelError> {
    use parquet::column::writer::ColumnCloseResult;
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let invalid = |dir: &Path, message: String| ModelError::Invalid {
        path: dir.display().to_string(),
        location: "merge".into(),
        message,
    };
    let mut readers = Vec::with_capacity(shards.len());
    for (file, start, dir) in shards {
        let reader = SerializedFileReader::new(
            file.try_clone().map_err(|source| ModelError::Io { path: dir.join("results.parquet"), source })?,
        )
        .map_err(|e| {
            invalid(dir, format!("its results.parquet is not a complete Parquet file ({e}); run the shard again"))
        })?;
        readers.push((file, reader, start, dir));
    }
    let schema = readers[0].1.metadata().file_metadata().schema_descr().root_schema_ptr();
    let mut writer = SerializedFileWriter::new(
        out,
        schema.clone(),
        Arc::new(
            WriterProperties::builder().set_created_by(format!("follicle-fem {}", env!("CARGO_PKG_VERSION"))).build(),
        ),
    )
    .map_err(parquet_error(label))?;
    let mut rows = 0;
    for ((file, reader, start, dir), &expected) in readers.iter().zip(expected_rows) {
        let meta = reader.metadata();
        if meta.file_metadata().schema_descr().root_schema_ptr() != schema {
            return Err(invalid(dir, "its results.parquet has other columns than the first shard's".into()));
        }
        let n = check_points(reader, *start)
            .map_err(|m| invalid(dir, format!("its results.parquet {m}; run the shard again")))?;
        if n != expected {
            return Err(invalid(
                dir,
                format!("its results.parquet has {n} rows but its shard.json declares {expected}; run the shard again"),
            ));
        }
        for rg in meta.row_groups() {
            let mut group = writer.next_row_group().map_err(parquet_error(label))?;
            for column in rg.columns() {
                let result = ColumnCloseResult {
                    bytes_written: column.compressed_size() as u64,
                    rows_written: rg.num_rows() as u64,
                    metadata: column.clone(),
                    bloom_filter: None,
                    column_index: None,
                    offset_index: None,
                };
                group.append_column(file, result).map_err(parquet_error(label))?;
            }
            group.close().map_err(parquet_error(label))?;
        }
        rows += n;
    }
    writer.close().map_err(parquet_error(label))?;
    Ok(rows)
}

/// Calls `each(inputs, feasible)` for every row of a `results.parquet` in order: the DOUBLE
/// columns 1..=`n` (the inputs after `point`), which must be finite, and the BOOLEAN
/// `feasible` column (the last). Reads the columns in lockstep batches of 2¹⁶ rows, so memory
/// does not grow with the file. Errors name the row and column, never a value; `hint` says how
/// to rewrite the file.
pub fn for_each_row(path: &Path, n: usize, hint: &str, mut each: impl FnMut(&[f64], bool)) -> Result<(), ModelError> {
    use parquet::column::reader::ColumnReader;
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let invalid = |message: String| ModelError::Invalid {
        path: path.display().to_string(),
        location: "results.parquet".into(),
        message: format!("{message}; {hint}"),
    };
    let file = std::fs::File::open(path).map_err(|source| ModelError::Io { path: path.to_path_buf(), source })?;
    let reader = SerializedFileReader::new(file).map_err(|e| invalid(format!("not a complete Parquet file ({e})")))?;
    let columns = reader.metadata().file_metadata().schema_descr().num_columns();
    if columns < n + 2 {
        return Err(invalid(format!("{columns} columns, fewer than `point`, {n} inputs and `feasible`")));
    }
    const BATCH: usize = 1 << 16;
    let (mut inputs, mut feasible) = (vec![Vec::with_capacity(BATCH); n], Vec::with_capacity(BATCH));
    let mut row = vec![0.0; n];
    let names: Vec<String> =
        reader.metadata().file_metadata().schema_descr().columns().iter().map(|c| c.name().to_string()).collect();
    // Rows before this batch (1-based rows in errors).
    let mut done = 0usize;
    for g in 0..reader.metadata().num_row_groups() {
        let unreadable = |e: parquet::errors::ParquetError| invalid(format!("row group {g} cannot be read ({e})"));
        let group = reader.get_row_group(g).map_err(unreadable)?;
        let mut doubles = Vec::with_capacity(n);
        for j in 1..=n {
            match group.get_column_reader(j).map_err(unreadable)? {
                ColumnReader::DoubleColumnReader(c) => doubles.push(c),
                _ => return Err(invalid(format!("column {j} is not DOUBLE"))),
            }
        }
        let ColumnReader::BoolColumnReader(mut flags) = group.get_column_reader(columns - 1).map_err(unreadable)?
        else {
            return Err(invalid("its last column is not the BOOLEAN `feasible`".into()));
        };
        loop {
            feasible.clear();
            let (count, _, _) = flags.read_records(BATCH, None, None, &mut feasible).map_err(unreadable)?;
            if count == 0 {
                break;
            }
            for (c, values) in doubles.iter_mut().zip(&mut inputs) {
                values.clear();
                // A read may stop at a page's end: read on until the batch is complete.
                while values.len() < count {
                    let (got, _, _) = c.read_records(count - values.len(), None, None, values).map_err(unreadable)?;
                    if got == 0 {
                        return Err(invalid(format!("row group {g} has columns of different lengths")));
                    }
                }
            }
            for (j, values) in inputs.iter().enumerate() {
                // The feasible summaries need finite inputs, as the study writes them.
                if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                    let name = super::feasible::column_label(&names[j + 1]);
                    return Err(invalid(format!("row {}, column {name}: not a finite number", done + i + 1)));
                }
            }
            for (i, &ok) in feasible.iter().enumerate() {
                row.iter_mut().zip(&inputs).for_each(|(r, values)| *r = values[i]);
                each(&row, ok);
            }
            done += count;
        }
    }
    Ok(())
}

/// Reads a results file's `point` column and checks that it counts up from `start`; returns
/// the number of rows, or what is wrong.
fn check_points<R: parquet::file::reader::ChunkReader + 'static>(
    reader: &parquet::file::reader::SerializedFileReader<R>,
    start: usize,
) -> Result<usize, String> {
    use parquet::column::reader::ColumnReader;
    use parquet::file::reader::FileReader;
    let meta = reader.metadata();
    let is_point = meta.file_metadata().schema_descr().columns().first().is_some_and(|c| c.name() == "point");
    if !is_point {
        return Err("has no `point` column first".into());
    }
    let mut next = start as i64;
    let mut values = Vec::new();
    for i in 0..meta.num_row_groups() {
        let group = reader.get_row_group(i).map_err(|e| format!("row group {i} cannot be read ({e})"))?;
        let ColumnReader::Int64ColumnReader(mut column) =
            group.get_column_reader(0).map_err(|e| format!("row group {i} cannot be read ({e})"))?
        else {
            return Err("has a `point` column that is not INT64".into());
        };
        loop {
            values.clear();
            let (records, _, _) = column
                .read_records(1 << 16, None, None, &mut values)
                .map_err(|e| format!("row group {i} cannot be read ({e})"))?;
            if records == 0 {
                break;
            }
            if let Some(k) = values.iter().zip(next..).position(|(&v, want)| v != want) {
                return Err(format!("has point {} where grid point {} belongs", values[k], next + k as i64));
            }
            next += values.len() as i64;
        }
    }
    Ok((next - start as i64) as usize)
}
