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

use super::run::{CsvLayout, PluginPoint, StudyWorker};
use super::{PointResult, Study, StudyResults};
use crate::error::ModelError;
use crate::plugin::Plugin;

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
}

/// One task's rows.
struct Block<P: Plugin> {
    bytes: Vec<u8>,
    feasible: usize,
    kept: Vec<PointResult<P>>,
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
        let range = range.start.min(self.points.len())..range.end.min(self.points.len());
        let bar = self.progress_bar(range.len(), progress);
        let template = self.worker()?;
        let io = |source| ModelError::Io { path: label.to_path_buf(), source };
        let layout = self.csv_layout();
        let header = layout.header_line();
        out.write_all(&header).map_err(io)?;
        let mut summary = StreamSummary { points: 0, feasible: 0, bytes: header.len() as u64, kept: None };
        let mut kept = Vec::new();
        self.in_pool(threads, || {
            // One worker per pool thread, created once: a task locks its thread's own worker,
            // so the lock is never contended.
            let workers: Vec<Mutex<StudyWorker<'_, P>>> =
                (0..rayon::current_num_threads()).map(|_| Mutex::new(template.clone())).collect();
            let mut pending: Option<Vec<Block<P>>> = None;
            let mut write = |blocks: Option<Vec<Block<P>>>, kept: &mut Vec<PointResult<P>>| {
                for b in blocks.into_iter().flatten() {
                    out.write_all(&b.bytes).map_err(io)?;
                    summary.bytes += b.bytes.len() as u64;
                    summary.feasible += b.feasible;
                    kept.extend(b.kept);
                }
                Ok::<(), ModelError>(())
            };
            let mut start = range.start;
            while start < range.end {
                let chunk = start..(start + CHUNK).min(range.end);
                start = chunk.end;
                let previous = pending.take();
                // Writing the last chunk overlaps solving this one.
                let (written, solved) =
                    rayon::join(|| write(previous, &mut kept), || self.solve_chunk(chunk, &layout, &workers, keep));
                written?;
                let solved = solved?;
                pending = Some(solved);
                bar.set_position((start - range.start) as u64);
            }
            write(pending.take(), &mut kept)
        })?;
        bar.finish_and_clear();
        summary.points = range.len();
        if keep {
            summary.kept = Some(StudyResults { study: self, points: kept });
        }
        Ok(summary)
    }

    /// Solves and formats the points of `chunk`, in parallel blocks, in order.
    fn solve_chunk(
        &self,
        chunk: Range<usize>,
        layout: &CsvLayout,
        workers: &[Mutex<StudyWorker<'_, P>>],
        keep: bool,
    ) -> Result<Vec<Block<P>>, ModelError> {
        let ext = self.ext();
        let blocks = chunk.len().div_ceil(BLOCK);
        (0..blocks)
            .into_par_iter()
            .map(|b| {
                let slot = rayon::current_thread_index().unwrap_or(0) % workers.len();
                let mut w = workers[slot].lock().unwrap_or_else(|e| e.into_inner());
                let points = chunk.start + b * BLOCK..(chunk.start + (b + 1) * BLOCK).min(chunk.end);
                let mut block = Block { bytes: Vec::with_capacity(points.len() * 96), feasible: 0, kept: Vec::new() };
                for i in points {
                    let (point, feasible) = self.solve_index(&mut w, i)?;
                    let w = &*w;
                    layout.push_row::<P>(
                        ext,
                        i,
                        (&w.point.vars, &w.params, &w.outputs),
                        &point,
                        feasible,
                        &mut block.bytes,
                    );
                    block.feasible += usize::from(feasible);
                    if keep {
                        block.kept.push(self.kept_point(w, point, feasible));
                    }
                }
                Ok(block)
            })
            .collect()
    }

    fn kept_point(&self, w: &StudyWorker<'_, P>, ext: PluginPoint<P>, feasible: bool) -> PointResult<P> {
        PointResult { vars: w.point.vars.clone(), params: w.params.clone(), outputs: w.outputs.clone(), feasible, ext }
    }
}
