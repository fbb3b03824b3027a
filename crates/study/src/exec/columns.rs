//! A run's results as columns, read in passes: one file of little-endian f64 per uncertain
//! parameter and per metric, and one byte per run for the status, in index order, in a scratch
//! folder of the output folder's staging (removed with it). The statistics and the report read
//! them a column at a time and hold none of them, so a merge of 10^8 runs needs memory for a
//! buffer per column, not for the runs. The compare and tuning kinds, whose runs are held anyway,
//! keep their columns in memory: the same passes read them.
//!
//! Built from `samples.csv` (the file every run and merge writes, in index order, each number in
//! its shortest round-trip form: the columns hold the bits the run computed).

use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use clutch::Status;

use super::results::SampleResult;
use super::results::parse_cells;
use crate::{Error, Result, refuse};

/// Rows read from a column file at once.
const BLOCK: usize = 8192;

/// Where the columns are.
enum Store {
    /// A folder of `c<k>.f64` files (k over the parameters, then the metrics) and `status.u8`.
    Files(PathBuf),
    /// In memory: the columns, then the statuses.
    Memory(Vec<Vec<f64>>, Vec<u8>),
}

/// The results of a run's rows 0..runs as columns: the uncertain parameters' values, then the
/// metrics of the study's table, and the statuses.
pub struct Columns {
    store: Store,
    /// Rows (runs).
    pub runs: u64,
    /// Uncertain parameters.
    pub params: usize,
    /// Metrics of the study's table.
    pub metrics: usize,
    /// Runs of a block: run i is one of the distribution's samples when i % block == 0 (with
    /// Sobol' indices d + 2, else 1).
    pub block: u64,
    /// The first failed sample of the distribution: its run index, status and reason (the report
    /// names it).
    pub first_failed: Option<(u64, Status, String)>,
    /// The first error reading a file: a pass stops there; [`Columns::check`] returns it.
    error: Mutex<Option<Error>>,
}

/// A column: a parameter's values or a metric.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Col {
    /// Uncertain parameter j.
    Param(usize),
    /// Metric m of the study's table.
    Metric(usize),
}

fn status_byte(s: Status) -> u8 {
    Status::ALL.iter().position(|x| *x == s).unwrap_or(0) as u8
}

impl Columns {
    /// The columns of a study's results (every run, in index order 0..n), in memory.
    pub fn of(robust: &crate::spec::Robust, results: &[SampleResult]) -> Columns {
        Columns::from_results(results, robust.uncertain.len(), robust.metrics.len(), robust.block_runs())
    }

    /// Columns in memory of results in index order 0..n (the compare and tuning kinds).
    pub fn from_results(results: &[SampleResult], params: usize, metrics: usize, block: u64) -> Columns {
        let mut cols = vec![Vec::with_capacity(results.len()); params + metrics];
        for r in results {
            for (j, v) in r.values.iter().enumerate() {
                cols[j].push(*v);
            }
            for m in 0..metrics {
                cols[params + m].push(r.metrics[m]);
            }
        }
        let first_failed = results
            .iter()
            .enumerate()
            .find(|(i, r)| *i as u64 % block == 0 && r.failed())
            .map(|(_, r)| (r.index, r.status, r.reason.to_string()));
        Columns {
            store: Store::Memory(cols, results.iter().map(|r| status_byte(r.status)).collect()),
            runs: results.len() as u64,
            params,
            metrics,
            block,
            first_failed,
            error: Mutex::new(None),
        }
    }

    /// Reads `csv` (a `samples.csv` with `header`: rows 0, 1, …, runs − 1 in order) into column
    /// files in the folder `dir` (made, emptied first). Refuses a row that does not parse and
    /// rows out of sequence, naming the file and the line.
    pub fn from_csv(
        csv: &Path,
        header: &[String],
        params: usize,
        metrics: usize,
        block: u64,
        dir: &Path,
    ) -> Result<Columns> {
        let file = std::fs::File::open(csv).map_err(Error::io(csv, "cannot read"))?;
        let mut rdr =
            csv::ReaderBuilder::new().flexible(true).from_reader(BufReader::with_capacity(1 << 20, file));
        let h: Vec<String> = rdr.headers()?.iter().map(String::from).collect();
        if h != header {
            refuse!("{}: unexpected header", csv.display());
        }
        let mut w = Writer::create(dir, params, metrics, block)?;
        let (mut rec, mut cells) = (csv::StringRecord::new(), Vec::with_capacity(params + metrics));
        while rdr.read_record(&mut rec)? {
            let (runs, line) = (w.runs, w.runs + 2);
            let Some((index, status)) = parse_cells(&rec, params, metrics, &mut cells) else {
                refuse!("{}: line {line} is not a result row of this study", csv.display());
            };
            if index != runs {
                refuse!(
                    "{}: line {line} holds run {index} where run {runs} belongs: some runs are missing or repeated",
                    csv.display()
                );
            }
            w.push(status, &cells, &rec[rec.len() - 1])?;
        }
        w.finish()
    }

    /// The distribution's samples: runs with index % block == 0.
    pub fn samples(&self) -> u64 {
        self.runs.div_ceil(self.block)
    }

    /// The error of a pass that stopped reading, if one did (the statistics computed since are
    /// then incomplete: the caller returns this instead).
    pub fn check(&self) -> Result<()> {
        match self.error.lock().unwrap_or_else(|e| e.into_inner()).take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    fn fail(&self, e: Error) {
        self.error.lock().unwrap_or_else(|e| e.into_inner()).get_or_insert(e);
    }

    fn index(&self, c: Col) -> usize {
        match c {
            Col::Param(j) => j,
            Col::Metric(m) => self.params + m,
        }
    }

    /// Calls `f(run, status, values of cols)` on every run in index order. A read error stops
    /// the pass ([`Columns::check`]).
    pub fn runs_pass(&self, cols: &[Col], f: &mut dyn FnMut(u64, Status, &[f64])) {
        self.pass(cols, self.runs, f)
    }

    /// [`Columns::runs_pass`] over the first `limit` runs (reading no further).
    pub fn pass(&self, cols: &[Col], limit: u64, f: &mut dyn FnMut(u64, Status, &[f64])) {
        match &self.store {
            Store::Memory(data, status) => {
                let mut row = vec![0.0; cols.len()];
                for (i, s) in status.iter().enumerate().take(limit.min(self.runs) as usize) {
                    for (k, c) in cols.iter().enumerate() {
                        row[k] = data[self.index(*c)][i];
                    }
                    f(i as u64, Status::ALL[*s as usize], &row);
                }
            }
            Store::Files(dir) => self.read(dir, "c", "status.u8", self.runs, cols, limit, f),
        }
    }

    /// Calls `f(sample, status, values of cols)` on the first `limit` of the distribution's
    /// samples in order, `sample` their number (run index / block). With Sobol' indices their
    /// rows have files of their own (a pass over the samples reads no other runs).
    pub fn samples_pass(&self, cols: &[Col], limit: u64, f: &mut dyn FnMut(u64, Status, &[f64])) {
        let k = self.block;
        match &self.store {
            Store::Files(dir) if k > 1 => self.read(dir, "s", "sstatus.u8", self.samples(), cols, limit, f),
            _ => self.pass(cols, limit.saturating_mul(k), &mut |i, s, v| {
                if i % k == 0 {
                    f(i / k, s, v)
                }
            }),
        }
    }

    /// A pass over the first `limit` of the `rows` rows of the files `<prefix><k>.f64` (the
    /// columns `cols`) and `status`.
    #[allow(clippy::too_many_arguments)]
    fn read(
        &self,
        dir: &Path,
        prefix: &str,
        status: &str,
        rows: u64,
        cols: &[Col],
        limit: u64,
        f: &mut dyn FnMut(u64, Status, &[f64]),
    ) {
        let limit = limit.min(rows);
        let mut row = vec![0.0; cols.len()];
        let open = |name: String| -> Result<BufReader<std::fs::File>> {
            let p = dir.join(name);
            let file = std::fs::File::open(&p).map_err(Error::io(&p, "cannot read"))?;
            Ok(BufReader::with_capacity(BLOCK * 8, file))
        };
        let readers: Result<Vec<_>> =
            cols.iter().map(|c| open(format!("{prefix}{}.f64", self.index(*c)))).collect();
        let (mut readers, mut status) = match readers.and_then(|r| Ok((r, open(status.into())?))) {
            Ok(r) => r,
            Err(e) => return self.fail(e),
        };
        let mut bytes = vec![0u8; BLOCK * 8];
        let mut block: Vec<Vec<f64>> = vec![Vec::with_capacity(BLOCK); cols.len()];
        let mut st = vec![0u8; BLOCK];
        let mut at = 0u64;
        while at < limit {
            let len = (limit - at).min(BLOCK as u64) as usize;
            let read = |r: &mut BufReader<std::fs::File>, buf: &mut [u8]| {
                r.read_exact(buf).map_err(Error::io(dir, "cannot read the result columns"))
            };
            if let Err(e) = read(&mut status, &mut st[..len]) {
                return self.fail(e);
            }
            for (r, b) in readers.iter_mut().zip(&mut block) {
                if let Err(e) = read(r, &mut bytes[..len * 8]) {
                    return self.fail(e);
                }
                b.clear();
                b.extend(
                    bytes[..len * 8]
                        .chunks_exact(8)
                        .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8]))),
                );
            }
            for i in 0..len {
                for (k, b) in block.iter().enumerate() {
                    row[k] = b[i];
                }
                let s = Status::ALL.get(st[i] as usize).copied().unwrap_or(Status::Failed);
                f(at + i as u64, s, &row);
            }
            at += len as u64;
        }
    }

    /// Run `index`'s values of `cols` (for the report's table of worst samples): a pass that
    /// stops there.
    pub fn row(&self, index: u64, cols: &[Col]) -> Vec<f64> {
        let mut out = vec![f64::NAN; cols.len()];
        self.pass(cols, index.saturating_add(1), &mut |i, _, v| {
            if i == index {
                out.copy_from_slice(v)
            }
        });
        out
    }
}

/// Writes the columns of a run's rows, given in index order 0, 1, … (a run appends its rows as
/// its journal does; [`Columns::from_csv`] parses them from samples.csv).
pub struct Writer {
    dir: PathBuf,
    /// The parameters' and metrics' files, then the statuses'; with blocks of runs (Sobol'
    /// indices) the same again for the distribution's samples alone (`s…`).
    files: Vec<(PathBuf, BufWriter<std::fs::File>)>,
    params: usize,
    metrics: usize,
    block: u64,
    /// Rows written.
    pub runs: u64,
    first_failed: Option<(u64, Status, String)>,
}

impl Writer {
    /// Column files of `params` parameters and `metrics` metrics in the folder `dir` (made,
    /// emptied first).
    pub fn create(dir: &Path, params: usize, metrics: usize, block: u64) -> Result<Writer> {
        std::fs::remove_dir_all(dir).ok();
        std::fs::create_dir_all(dir).map_err(Error::io(dir, "cannot create"))?;
        let k = params + metrics;
        let mut names: Vec<String> =
            (0..k).map(|c| format!("c{c}.f64")).chain(["status.u8".into()]).collect();
        if block > 1 {
            names.extend((0..k).map(|c| format!("s{c}.f64")).chain(["sstatus.u8".into()]));
        }
        let files = names
            .iter()
            .map(|name| {
                let p = dir.join(name);
                let f = std::fs::OpenOptions::new()
                    .write(true)
                    .create_new(true)
                    .open(&p)
                    .map_err(Error::io(&p, "cannot create"))?;
                Ok((p, BufWriter::with_capacity(1 << 16, f)))
            })
            .collect::<Result<_>>()?;
        Ok(Writer { dir: dir.to_path_buf(), files, params, metrics, block, runs: 0, first_failed: None })
    }

    /// Appends the next row: its status, its numbers (the parameters, then the metrics) and the
    /// reason of its status.
    pub fn push(&mut self, status: Status, cells: &[f64], reason: &str) -> Result<()> {
        let (k, index) = (self.params + self.metrics, self.runs);
        let sample = index % self.block == 0;
        let copies: &[usize] = if self.block > 1 && sample { &[0, k + 1] } else { &[0] };
        for &at in copies {
            for (c, v) in cells.iter().enumerate() {
                let (p, w) = &mut self.files[at + c];
                w.write_all(&v.to_le_bytes()).map_err(Error::io(p.as_path(), "cannot write"))?;
            }
            let (p, w) = &mut self.files[at + k];
            w.write_all(&[status_byte(status)]).map_err(Error::io(p.as_path(), "cannot write"))?;
        }
        if self.first_failed.is_none() && status.failed() && sample {
            self.first_failed = Some((index, status, reason.to_string()));
        }
        self.runs += 1;
        Ok(())
    }

    /// Appends a result (the next row).
    pub fn push_result(&mut self, r: &SampleResult) -> Result<()> {
        if r.index != self.runs {
            refuse!("the result columns got run {} where run {} belongs", r.index, self.runs);
        }
        let cells: Vec<f64> =
            r.values.iter().copied().chain(r.metrics[..self.metrics].iter().copied()).collect();
        self.push(r.status, &cells, &r.reason)
    }

    /// The columns written.
    pub fn finish(self) -> Result<Columns> {
        for (p, mut w) in self.files {
            w.flush().map_err(Error::io(p, "cannot write"))?;
        }
        Ok(Columns {
            store: Store::Files(self.dir),
            runs: self.runs,
            params: self.params,
            metrics: self.metrics,
            block: self.block,
            first_failed: self.first_failed,
            error: Mutex::new(None),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exec::results::{header, to_csv};
    use clutch::Metrics;

    fn results(n: u64) -> Vec<SampleResult> {
        (0..n)
            .map(|i| {
                let mut r = SampleResult::failure(
                    i,
                    Box::new([i as f64 * 0.1, -(i as f64)]),
                    format!("why, \"{i}\""),
                );
                if i % 3 != 0 {
                    r.status = Status::Locked;
                    r.reason = "".into();
                    r.metrics[0] = 1.0 / (i as f64 + 0.5);
                    r.metrics[1] = if i % 5 == 0 { f64::NAN } else { -0.0 };
                }
                r
            })
            .collect()
    }

    fn dir(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("columns-test-{}-{name}", std::process::id()))
    }

    /// Every pass reads the same rows, bit for bit, from the files a samples.csv becomes and from
    /// memory; the first failed sample and its reason come along; partial passes stop early.
    #[test]
    fn files_and_memory_give_the_same_passes() {
        let (params, metrics) = (vec!["a".to_string(), "b".to_string()], &Metrics::TABLE[..2]);
        let rows = results(20_000);
        let h = header(&params, metrics);
        let d = dir("same");
        std::fs::create_dir_all(&d).unwrap();
        let csv = d.join("samples.csv");
        std::fs::write(&csv, to_csv(&h, &rows).unwrap()).unwrap();
        let files = Columns::from_csv(&csv, &h, 2, 2, 2, &d.join("cols")).unwrap();
        let mem = Columns::from_results(&rows, 2, 2, 2);
        let read = |c: &Columns, cols: &[Col], limit: u64| {
            let mut out = Vec::new();
            c.samples_pass(cols, limit, &mut |s, st, v| {
                out.push((s, st, v.iter().map(|x| x.to_bits()).collect::<Vec<_>>()))
            });
            out
        };
        let all = [Col::Metric(1), Col::Param(0), Col::Metric(0), Col::Param(1)];
        assert_eq!(read(&files, &all, u64::MAX), read(&mem, &all, u64::MAX));
        assert_eq!(read(&files, &all, u64::MAX).len(), 10_000);
        assert_eq!(read(&files, &[], 777).len(), 777);
        assert_eq!(files.first_failed, mem.first_failed);
        assert_eq!(files.first_failed, Some((0, Status::Failed, "why, \"0\"".to_string())));
        assert_eq!(files.row(13, &[Col::Param(1)]), vec![-13.0]);
        files.check().unwrap();
        std::fs::remove_dir_all(&d).unwrap();
    }

    /// A samples.csv whose rows skip or repeat a run, or that is not the study's, is refused with
    /// the file and the line; a column file cut short stops the pass with the error.
    #[test]
    fn bad_files_are_refused_with_the_line() {
        let (params, metrics) = (vec!["a".to_string(), "b".to_string()], &Metrics::TABLE[..2]);
        let h = header(&params, metrics);
        let d = dir("bad");
        std::fs::create_dir_all(&d).unwrap();
        let csv = d.join("samples.csv");
        let mut rows = results(10);
        rows.remove(4);
        std::fs::write(&csv, to_csv(&h, &rows).unwrap()).unwrap();
        let e = Columns::from_csv(&csv, &h, 2, 2, 1, &d.join("cols")).err().unwrap().to_string();
        assert!(e.contains("samples.csv: line 6 holds run 5 where run 4 belongs"), "{e}");
        std::fs::write(&csv, "index,a,b,x,y,status,reason\n").unwrap();
        let e = Columns::from_csv(&csv, &h, 2, 2, 1, &d.join("cols")).err().unwrap().to_string();
        assert!(e.contains("unexpected header"), "{e}");
        let mut text = String::from_utf8(to_csv(&h, &results(3)).unwrap()).unwrap();
        text.push_str("3,0.3,oops,1,1,locked,\n");
        std::fs::write(&csv, text).unwrap();
        let e = Columns::from_csv(&csv, &h, 2, 2, 1, &d.join("cols")).err().unwrap().to_string();
        assert!(e.contains("line 5 is not a result row of this study"), "{e}");
        // A column file cut short: the pass stops, check() says why.
        std::fs::write(&csv, to_csv(&h, &results(100)).unwrap()).unwrap();
        let c = Columns::from_csv(&csv, &h, 2, 2, 1, &d.join("cols")).unwrap();
        std::fs::write(d.join("cols").join("c1.f64"), [0u8; 80]).unwrap();
        let mut seen = 0;
        c.runs_pass(&[Col::Param(1)], &mut |_, _, _| seen += 1);
        assert_eq!(seen, 0);
        assert!(c.check().err().unwrap().to_string().contains("cannot read the result columns"));
        std::fs::remove_dir_all(&d).unwrap();
    }
}
