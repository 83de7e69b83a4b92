//! Streaming a study to its `results.csv`: points generated from their index, solved in
//! parallel in ordered chunks and written as each chunk is finished, while the next one is
//! solved. Memory does not grow with the number of points: at most two chunks of rows are
//! held at a time (see [`CHUNK`]), plus one solver per thread. The bytes are those of
//! [`super::StudyResults::csv`], for any thread count: each point is solved on its own and
//! the rows are written in point order.

use std::io::Write;
use std::ops::Range;
use std::path::Path;
use std::sync::Mutex;

use rayon::prelude::*;

use super::columnar::{ColumnType, Columns, Format, ParquetRows};
use super::feasible::Region;
use super::run::{CsvLayout, PluginPoint, StudyWorker};
use super::{GridPoint, PointResult, Study, StudyResults};
use crate::error::ModelError;
use crate::plugin::{Plugin, StudyExtension as _};

/// Points per ordered chunk: big enough that both threads stay busy between two writes, small
/// enough that two chunks of rows (about 2 × 32768 × 80 B ≈ 5 MB for a typical study) are
/// all the memory a run holds beyond its model and solvers.
pub const CHUNK: usize = 1 << 15;

/// Points per parallel task within a chunk (64 tasks per chunk balance two to a few dozen
/// threads; a task costs about 0.5 ms).
const BLOCK: usize = 512;

/// What a streaming run did.
#[derive(Debug, Clone)]
pub struct StreamSummary<'s, P: Plugin> {
    /// Points solved.
    pub points: usize,
    /// Of them, feasible (every rule holds; all points when there are no rules).
    pub feasible: usize,
    /// Bytes written, header included.
    pub bytes: u64,
    /// Every point's results, when asked for (memory grows with the points).
    pub kept: Option<StudyResults<'s, P>>,
    /// The feasible region over the input columns, for a study with rules (accumulated while
    /// solving: `feasible.csv` needs no second reading of the results).
    pub region: Option<Region>,
}

/// A pool thread's worker and its share of the feasible region.
type Slot<'s, P> = Mutex<(StudyWorker<'s, P>, Option<Region>)>;

/// One task's rows.
struct Block<P: Plugin> {
    rows: Rows,
    feasible: usize,
    kept: Vec<PointResult<P>>,
}

/// A block's rows, as its format holds them.
enum Rows {
    Csv(Vec<u8>),
    Columns(Columns),
}

/// CSV row buffers of written blocks, for the next chunk's blocks: a fresh buffer's pages are
/// faulted in as its rows are pushed (the allocator returns freed ones to the system), a
/// reused one's are not. It holds at most two chunks' buffers, as the run does anyway.
#[derive(Default)]
struct Buffers(Mutex<Vec<Vec<u8>>>);

impl Buffers {
    fn take(&self, capacity: usize) -> Vec<u8> {
        let reused = self.0.lock().unwrap_or_else(|e| e.into_inner()).pop();
        reused.unwrap_or_else(|| Vec::with_capacity(capacity))
    }

    fn give_back(&self, mut bytes: Vec<u8>) {
        bytes.clear();
        self.0.lock().unwrap_or_else(|e| e.into_inner()).push(bytes);
    }
}

impl<P: Plugin> Block<P> {
    fn new(format: Format, layout: &CsvLayout, points: usize, ext: &P::Study, buffers: &Buffers) -> Self {
        let rows = match format {
            Format::Csv => Rows::Csv(buffers.take(points * 96)),
            Format::Parquet => Rows::Columns(Columns::new(layout, &ext.column_types())),
        };
        Block { rows, feasible: 0, kept: Vec::new() }
    }
}

/// A writer that counts the bytes through it.
struct Counted<'o, W> {
    inner: &'o mut W,
    bytes: u64,
}

impl<W: Write> Write for Counted<'_, W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.bytes += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Where the rows go.
enum Sink<'o, W: Write + Send> {
    Csv(&'o mut W),
    Parquet(ParquetRows<&'o mut W>),
}

impl<'o, W: Write + Send> Sink<'o, W> {
    /// Starts the table: the CSV header, or the Parquet schema.
    fn open(
        format: Format,
        out: &'o mut W,
        layout: &CsvLayout,
        types: Vec<ColumnType>,
        label: &Path,
    ) -> Result<Self, ModelError> {
        Ok(match format {
            Format::Csv => {
                out.write_all(&layout.header_line()).map_err(io(label))?;
                Sink::Csv(out)
            }
            Format::Parquet => Sink::Parquet(ParquetRows::new(out, layout, &types, label)?),
        })
    }

    /// Writes one chunk's blocks, in order.
    fn write<P: Plugin>(&mut self, blocks: &[Block<P>], label: &Path) -> Result<(), ModelError> {
        match self {
            Sink::Csv(out) => {
                for b in blocks {
                    if let Rows::Csv(bytes) = &b.rows {
                        out.write_all(bytes).map_err(io(label))?;
                    }
                }
                Ok(())
            }
            Sink::Parquet(p) => p.write_group(
                blocks.iter().filter_map(|b| match &b.rows {
                    Rows::Columns(c) => Some(c),
                    Rows::Csv(_) => None,
                }),
                label,
            ),
        }
    }

    fn finish(self, label: &Path) -> Result<(), ModelError> {
        match self {
            Sink::Csv(out) => out.flush().map_err(io(label)),
            Sink::Parquet(p) => p.finish(label),
        }
    }
}

fn io(label: &Path) -> impl Fn(std::io::Error) -> ModelError + '_ {
    move |source| ModelError::Io { path: label.to_path_buf(), source }
}

impl<P: Plugin> Study<P> {
    /// Solves the points in `range` and writes their `results.csv` (header first) to `out` as
    /// they are finished, in point order; `label` names `out` in error messages. With `keep`,
    /// every point's results are also returned (for figures and plugin files). On an error the
    /// output holds a prefix of the rows: write to a temporary file and rename it on success.
    pub fn run_streaming<W: Write + Send>(
        &self,
        range: Range<usize>,
        threads: Option<usize>,
        progress: bool,
        keep: bool,
        out: &mut W,
        label: &Path,
    ) -> Result<StreamSummary<'_, P>, ModelError> {
        self.run_streaming_as(Format::Csv, range, threads, progress, keep, out, label)
    }

    /// As [`Self::run_streaming`], writing the results table in `format` (`results.parquet`:
    /// one row group per chunk of [`CHUNK`] points).
    #[allow(clippy::too_many_arguments)] // run_streaming's arguments and the format
    pub fn run_streaming_as<W: Write + Send>(
        &self,
        format: Format,
        range: Range<usize>,
        threads: Option<usize>,
        progress: bool,
        keep: bool,
        out: &mut W,
        label: &Path,
    ) -> Result<StreamSummary<'_, P>, ModelError> {
        let range = range.start.min(self.points.len())..range.end.min(self.points.len());
        let bar = self.progress_bar(range.len(), progress);
        let template = self.worker()?;
        let layout = self.csv_layout();
        let mut counted = Counted { inner: out, bytes: 0 };
        let mut sink = Sink::open(format, &mut counted, &layout, self.ext().column_types(), label)?;
        let mut summary = StreamSummary { points: 0, feasible: 0, bytes: 0, kept: None, region: None };
        let mut kept = Vec::new();
        let region = self.in_pool(threads, || {
            // The region's bins need each input's range first: from the points alone, no solve.
            let ranges = if layout.has_rules() { Some(self.input_ranges(range.clone(), &layout)?) } else { None };
            // One worker per pool thread, created once: a task locks its thread's own worker,
            // so the lock is never contended.
            let workers: Vec<Slot<'_, P>> =
                (0..rayon::current_num_threads()).map(|_| Mutex::new((template.clone(), ranges.clone()))).collect();
            let mut pending: Option<Vec<Block<P>>> = None;
            let buffers = Buffers::default();
            let mut write = |blocks: Option<Vec<Block<P>>>, kept: &mut Vec<PointResult<P>>| {
                let Some(blocks) = blocks else { return Ok(()) };
                sink.write(&blocks, label)?;
                for b in blocks {
                    summary.feasible += b.feasible;
                    kept.extend(b.kept);
                    if let Rows::Csv(bytes) = b.rows {
                        buffers.give_back(bytes);
                    }
                }
                Ok::<(), ModelError>(())
            };
            let mut start = range.start;
            while start < range.end {
                let chunk = start..(start + CHUNK).min(range.end);
                start = chunk.end;
                let previous = pending.take();
                // Writing the last chunk overlaps solving this one.
                let (written, solved) = rayon::join(
                    || write(previous, &mut kept),
                    || self.solve_chunk(chunk, (&layout, format), (&workers, &buffers), keep),
                );
                written?;
                let solved = solved?;
                pending = Some(solved);
                bar.set_position((start - range.start) as u64);
            }
            write(pending.take(), &mut kept)?;
            // Counts add up in any order: the region does not depend on the thread count.
            Ok(workers.into_iter().filter_map(|m| m.into_inner().unwrap_or_else(|e| e.into_inner()).1).reduce(
                |mut a, b| {
                    a.merge(&b);
                    a
                },
            ))
        })?;
        sink.finish(label)?;
        bar.finish_and_clear();
        summary.points = range.len();
        summary.bytes = counted.bytes;
        summary.region = region;
        if keep {
            summary.kept = Some(StudyResults { study: self, points: kept });
        }
        Ok(summary)
    }

    /// Solves and formats the points of `chunk`, in parallel blocks, in order.
    fn solve_chunk(
        &self,
        chunk: Range<usize>,
        (layout, format): (&CsvLayout, Format),
        (workers, buffers): (&[Slot<'_, P>], &Buffers),
        keep: bool,
    ) -> Result<Vec<Block<P>>, ModelError> {
        let ext = self.ext();
        let blocks = chunk.len().div_ceil(BLOCK);
        (0..blocks)
            .into_par_iter()
            .map(|b| {
                let slot = rayon::current_thread_index().unwrap_or(0) % workers.len();
                let mut guard = workers[slot].lock().unwrap_or_else(|e| e.into_inner());
                let (w, region) = &mut *guard;
                let points = chunk.start + b * BLOCK..(chunk.start + (b + 1) * BLOCK).min(chunk.end);
                let mut block = Block::new(format, layout, points.len(), ext, buffers);
                for i in points {
                    let (point, feasible) = self.solve_index(w, i)?;
                    let row = (&w.point.vars[..], &w.params[..], &w.outputs[..]);
                    if let Some(region) = region.as_mut() {
                        region.count(layout.inputs(row.0, row.1).copied(), feasible);
                    }
                    match &mut block.rows {
                        Rows::Csv(bytes) => {
                            layout.push_row::<P>(ext, i, row, &point, feasible, &mut w.formatted, bytes)
                        }
                        Rows::Columns(c) => c.push::<P>(layout, ext, i, row, &point, feasible),
                    }
                    block.feasible += usize::from(feasible);
                    if keep {
                        block.kept.push(self.kept_point(w, point, feasible));
                    }
                }
                Ok(block)
            })
            .collect()
    }

    /// Pass 1 of the feasible region of the points in `range`: each input column's range, from
    /// the points' values alone (parameters are evaluated only for coupled axes), in parallel.
    fn input_ranges(&self, range: Range<usize>, layout: &CsvLayout) -> Result<Region, ModelError> {
        let names = layout.input_names();
        let coupled = layout.has_coupled();
        // A grid's ranges follow from its axes: no pass over the points.
        let mut region = Region::new(names);
        if !coupled && self.points.visit_grid_values(range.clone(), |column, vars| region.widen_columns(column, vars)) {
            region.fix_scales();
            return Ok(region);
        }
        let mut region = (0..range.len().div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| -> Result<Region, ModelError> {
                let mut region = Region::new(names);
                let mut point = GridPoint { vars: Vec::new(), overrides: Vec::new() };
                let (mut values, mut params) = (Vec::new(), Vec::new());
                for i in range.start + c * CHUNK..(range.start + (c + 1) * CHUNK).min(range.end) {
                    self.points.fill(i, &mut point);
                    if coupled {
                        self.model
                            .evaluate_into(&point.overrides, &mut values)
                            .map_err(|e| self.at_point(&point, e))?;
                        params.clear();
                        params.extend(self.varied_params.iter().map(|&k| values[k]));
                    }
                    region.widen(layout.inputs(&point.vars, &params).copied());
                }
                Ok(region)
            })
            .try_reduce(
                || Region::new(names),
                |mut a, b| {
                    a.merge(&b);
                    Ok(a)
                },
            )?;
        region.fix_scales();
        Ok(region)
    }

    fn kept_point(&self, w: &StudyWorker<'_, P>, ext: PluginPoint<P>, feasible: bool) -> PointResult<P> {
        PointResult { vars: w.point.vars.clone(), params: w.params.clone(), outputs: w.outputs.clone(), feasible, ext }
    }
}
