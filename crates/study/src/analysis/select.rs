//! Exact order statistics and average ranks of a population too large to hold in memory, read in
//! passes ([`Pass`]): up to 10^8 values with a few tens of MB of working memory.
//!
//! # Algorithm
//!
//! Every value is mapped to a u64 key whose unsigned order is `f64::total_cmp`'s (negative values
//! have all bits flipped, positive ones the sign bit set), so exact selection is selection of
//! integers, done by most-significant-digit radix selection with 16-bit digits (Knuth, *TAOCP*
//! vol. 3, §5.2.5; the multi-pass selection with bounded storage of Munro & Paterson, "Selection
//! and sorting with limited storage", Theor. Comput. Sci. 12, 1980):
//!
//! - A population of at most the budget ([`BUDGET`] values) is read in one pass and sorted.
//! - Otherwise a pass counts the histogram of the top 16 key bits: a *bucket* (the keys sharing
//!   a prefix) then has a known count and a known offset in the ascending order. A bucket of at
//!   most the budget is *gathered*: a pass collects its keys, which are sorted (buckets are
//!   disjoint key ranges, so several gathered in one pass, at most the budget of keys in all, sort
//!   together). A larger bucket is *refined*: a histogram pass restricted to its prefix counts its
//!   next 16 bits, down to all 64 (a bucket of one key needs no gathering: its value is the key; a
//!   bucket whose smallest and largest key agree, which every histogram pass records, is one too).
//!   One pass counts up to 64 histograms and gathers at the same time.
//! - [`order_statistics`] follows only the buckets holding a requested position, grouped so that
//!   any number of positions share the passes: a round per digit (at most four), in which the
//!   smallest buckets are gathered (up to the budget) and the rest refined, 64 a pass.
//! - [`ranks`] follows every bucket: for ranking, -0.0 is keyed as +0.0 (they are equal by `==`),
//!   so equal values have equal keys and a run of ties never spans two buckets. Gathered buckets,
//!   packed into chunks of at most the budget (first fit by decreasing count), are collected with
//!   their sample positions and sorted by key; the average rank of each run of ties is computed
//!   from its 0-based bounds as the in-memory reference does, `(start + end + 1) as f64 / 2.0`,
//!   and written with the position to a scratch file, in position order: one *run* a chunk. The
//!   values of a one-key bucket all share one rank, and a pass streams their positions to the file
//!   without holding them. Finally the ranks are delivered in sample order, a block of budget
//!   positions at a time: every run is sorted by position, so each block reads the next records
//!   of every run, and the file is read once in all.
//!
//! # Bounds (with the budget B = [`BUDGET`] = 2^22)
//!
//! - [`order_statistics`]: memory 8 B (keys, 32 MB) + 64 histograms of 2^16 u64 (32 MB) + O(positions);
//!   one pass if n ≤ B, else at most four rounds, each of ⌈refined buckets / 64⌉ passes (at least
//!   one): at most 4 passes for up to 64 positions.
//! - [`ranks`]: memory 32 B a gathered value (128 MB) + the histograms (32 MB) while ranking,
//!   8 B (32 MB) + a read buffer of at most 128 kB a run while delivering; scratch file 16 bytes a
//!   value; passes: one if n ≤ B (no file), else at most about 2n/B + 4 (chunks) plus the
//!   histogram passes (a few).
//!
//! The results are exact: bit for bit the sorted population's elements, and the reference
//! average ranks (`stats::ranks`).

use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A population read in passes: each call calls `f` on every value, in sample order.
pub type Pass<'a> = &'a (dyn Fn(&mut dyn FnMut(f64)) + Sync);

/// Most values held in memory at once by [`order_statistics`] and [`ranks`] (a power of two, about 4 M:
/// 32 MB of keys).
pub const BUDGET: usize = 1 << 22;

/// Bits of a radix digit.
const DIGIT: u32 = 16;
/// Values of a digit (counters of a histogram).
const DIGITS: usize = 1 << DIGIT;
/// Most histograms counted in one pass (64 × 2^16 u64: 32 MB).
const HISTOGRAMS: usize = 64;
/// Bytes of a rank record: position, rank bits (both u64 little-endian).
const RECORD: usize = 16;

/// The u64 whose unsigned order is the `total_cmp` order of `v`.
fn key(v: f64) -> u64 {
    let b = v.to_bits();
    if b >> 63 == 1 { !b } else { b | 1 << 63 }
}

/// The value of a [`key`].
fn value(k: u64) -> f64 {
    f64::from_bits(if k >> 63 == 1 { k & !(1 << 63) } else { !k })
}

/// The key for ranking: -0.0 as +0.0 (equal by `==`, so they tie).
fn rank_key(v: f64) -> u64 {
    key(if v == 0.0 { 0.0 } else { v })
}

/// The 16 bits of `k` after its top `level` bits (`level` ≤ 48).
fn digit(k: u64, level: u32) -> usize {
    ((k >> (64 - DIGIT - level)) & (DIGITS as u64 - 1)) as usize
}

/// The buckets a pass looks at, all of one level, by prefix: a bit set of their top 16 bits
/// rejects most other keys, a binary search finds the bucket.
struct Lookup<A> {
    level: u32,
    prefixes: Vec<u64>,
    actions: Vec<A>,
    top: Vec<u64>,
}

impl<A: Copy> Lookup<A> {
    /// The lookup of buckets (prefix, action) at `level` (at level 0, the one bucket of all keys).
    fn new(level: u32, mut entries: Vec<(u64, A)>) -> Self {
        entries.sort_unstable_by_key(|e| e.0);
        debug_assert!(level > 0 || entries.len() <= 1);
        let mut top = vec![0u64; DIGITS / 64];
        if level > 0 {
            for e in &entries {
                let t = (e.0 >> (level - DIGIT)) as usize;
                top[t / 64] |= 1 << (t % 64);
            }
        }
        let (prefixes, actions) = entries.into_iter().unzip();
        Lookup { level, prefixes, actions, top }
    }

    /// The action of the bucket holding `k`, if the pass looks at it.
    #[inline]
    fn find(&self, k: u64) -> Option<A> {
        if self.level == 0 {
            return self.actions.first().copied();
        }
        let t = (k >> 48) as usize;
        if (self.top[t / 64] >> (t % 64)) & 1 == 0 {
            return None;
        }
        self.prefixes.binary_search(&(k >> (64 - self.level))).ok().map(|i| self.actions[i])
    }
}

/// The histograms of one pass: the next digit's counts, and the smallest and largest key, of each
/// refined bucket.
struct Histograms {
    counts: Vec<u64>,
    min: Vec<u64>,
    max: Vec<u64>,
}

impl Histograms {
    /// Empty histograms of `m` buckets.
    fn new(m: usize) -> Self {
        Histograms { counts: vec![0; m * DIGITS], min: vec![u64::MAX; m], max: vec![0; m] }
    }

    /// Counts key `k` of bucket `j` at `level`.
    #[inline]
    fn add(&mut self, j: usize, k: u64, level: u32) {
        self.counts[j * DIGITS + digit(k, level)] += 1;
        self.min[j] = self.min[j].min(k);
        self.max[j] = self.max[j].max(k);
    }

    /// Calls `f(prefix, offset, count, one key)` on every non-empty sub-bucket of bucket `j`
    /// (prefix `p` at `level`, first at `offset` in the ascending order, `count` keys), in key
    /// order; `one key` is the key of a sub-bucket known to hold a single key. Panics if the
    /// counts do not add up to `count` (a pass that yields other values than before).
    fn split(
        &self,
        j: usize,
        p: u64,
        level: u32,
        offset: u64,
        count: u64,
        mut f: impl FnMut(u64, u64, u64, Option<u64>),
    ) {
        let h = &self.counts[j * DIGITS..(j + 1) * DIGITS];
        assert_eq!(h.iter().sum::<u64>(), count, "a pass yielded other values than the one before");
        let single = self.min[j] == self.max[j];
        let mut at = offset;
        for (d, &c) in h.iter().enumerate().filter(|(_, c)| **c > 0) {
            let sub = (p << DIGIT) | d as u64;
            let one = if level + DIGIT == 64 {
                Some(sub)
            } else if single {
                Some(self.min[j])
            } else {
                None
            };
            f(sub, at, c, one);
            at += c;
        }
    }
}

/// The values of the population at 0-based positions `at` of its ascending order by `f64::total_cmp`
/// (so -0.0 sorts before +0.0, and ±inf are ordinary values), in the order of `at` (any order, repeats
/// allowed).
///
/// `n` is the number of values a pass yields. Panics only on a broken contract (an `at` ≥ n, or a
/// pass yielding other than n values, or other values than the pass before). The result equals, bit
/// for bit, the sorted population's elements at `at`. Memory and passes: see the module docs.
pub fn order_statistics(pass: Pass<'_>, n: u64, at: &[u64]) -> Vec<f64> {
    order_statistics_with(pass, n, at, BUDGET)
}

/// A bucket of keys holding requested positions.
struct Wanted {
    prefix: u64,
    offset: u64,
    count: u64,
    /// (position in the ascending order, index of the result), by position.
    wants: Vec<(u64, usize)>,
}

/// What a pass of [`order_statistics_with`] does with the keys of a bucket.
#[derive(Clone, Copy)]
enum Find {
    Refine(usize),
    Gather,
}

/// [`order_statistics`] holding at most `budget` keys at once.
fn order_statistics_with(pass: Pass<'_>, n: u64, at: &[u64], budget: usize) -> Vec<f64> {
    assert!(budget >= 1);
    assert!(at.iter().all(|&k| k < n), "a position is not below the population's size {n}");
    let mut out = vec![0.0; at.len()];
    if at.is_empty() {
        return out;
    }
    if n <= budget as u64 {
        let mut keys = Vec::with_capacity(n as usize);
        let mut seen = 0u64;
        pass(&mut |v| {
            if seen < n {
                keys.push(key(v));
            }
            seen += 1;
        });
        assert_eq!(seen, n, "a pass yielded other than n values");
        keys.sort_unstable();
        for (o, &k) in out.iter_mut().zip(at) {
            *o = value(keys[k as usize]);
        }
        return out;
    }
    let mut wants: Vec<(u64, usize)> = at.iter().copied().zip(0..).collect();
    wants.sort_unstable();
    let mut open = vec![Wanted { prefix: 0, offset: 0, count: n, wants }];
    let mut level = 0;
    while !open.is_empty() {
        // Gather the smallest buckets while they fit, refine the others.
        open.sort_unstable_by_key(|b| b.count);
        let mut room = budget as u64;
        let mut gather = Vec::new();
        let mut refine = Vec::new();
        for b in open {
            if b.count <= room && refine.is_empty() {
                room -= b.count;
                gather.push(b);
            } else {
                refine.push(b);
            }
        }
        gather.sort_unstable_by_key(|b| b.prefix);
        refine.sort_unstable_by_key(|b| b.prefix);
        let gathered = (budget as u64 - room) as usize;
        let passes = refine.len().div_ceil(HISTOGRAMS).max(usize::from(!gather.is_empty()));
        let mut next = Vec::new();
        let mut groups = refine.chunks(HISTOGRAMS);
        for p in 0..passes {
            let group = groups.next().unwrap_or(&[]);
            let gathering = p == 0 && !gather.is_empty();
            let mut entries: Vec<(u64, Find)> =
                group.iter().enumerate().map(|(j, b)| (b.prefix, Find::Refine(j))).collect();
            if gathering {
                entries.extend(gather.iter().map(|b| (b.prefix, Find::Gather)));
            }
            let lookup = Lookup::new(level, entries);
            let mut hist = Histograms::new(group.len());
            let cap = if gathering { gathered } else { 0 };
            let mut keys = Vec::with_capacity(cap);
            let (mut seen, mut over) = (0u64, false);
            pass(&mut |v| {
                seen += 1;
                let k = key(v);
                match lookup.find(k) {
                    Some(Find::Refine(j)) => hist.add(j, k, level),
                    Some(Find::Gather) if keys.len() < cap => keys.push(k),
                    Some(Find::Gather) => over = true,
                    None => {}
                }
            });
            assert!(
                seen == n && !over && keys.len() == cap,
                "a pass yielded other values than the one before"
            );
            if gathering {
                keys.sort_unstable();
                let mut base = 0;
                for b in &gather {
                    for &(k, o) in &b.wants {
                        out[o] = value(keys[base + (k - b.offset) as usize]);
                    }
                    base += b.count as usize;
                }
            }
            for (j, b) in group.iter().enumerate() {
                let mut wants = b.wants.iter().copied().peekable();
                hist.split(j, b.prefix, level, b.offset, b.count, |prefix, offset, count, one| {
                    let mut mine = Vec::new();
                    while let Some(w) = wants.next_if(|w| w.0 < offset + count) {
                        mine.push(w);
                    }
                    if mine.is_empty() {
                    } else if let Some(k) = one {
                        mine.iter().for_each(|&(_, o)| out[o] = value(k));
                    } else {
                        next.push(Wanted { prefix, offset, count, wants: mine });
                    }
                });
            }
        }
        open = next;
        level += DIGIT;
    }
    out
}

/// Average ranks (1-based; values equal by `==`, so -0.0 and +0.0 tie, share the mean of their ranks)
/// of the population, delivered to `sink` in sample order, one call per value: the same numbers, bit
/// for bit, as `stats::ranks` applied to all values.
///
/// `n` is the number of values a pass yields. Values are never NaN (the caller filters); ±inf may
/// occur. `scratch` is a folder where a temporary file is made (above [`BUDGET`] values: 16 bytes a
/// value), removed before returning, also on error or panic. Panics only on a broken contract (a
/// pass yielding other than n values, or other values than the pass before). Memory and passes: see
/// the module docs.
pub fn ranks(pass: Pass<'_>, n: u64, scratch: &Path, sink: &mut dyn FnMut(f64)) -> io::Result<()> {
    ranks_with(pass, n, scratch, sink, BUDGET)
}

/// Calls `f(index, rank)` on every (key, index) of `sorted` (ascending by key, ties in any order; the keys of one
/// bucket, whose first is at 0-based `offset` in the ascending order of all) with the average rank
/// of its run of ties, computed as `stats::ranks` does.
fn tie_ranks(sorted: &[(u64, u32)], offset: u64, mut f: impl FnMut(u32, f64)) {
    let mut start = 0;
    while start < sorted.len() {
        let mut end = start + 1;
        while end < sorted.len() && sorted[end].0 == sorted[start].0 {
            end += 1;
        }
        let avg = (offset + start as u64 + offset + end as u64 + 1) as f64 / 2.0;
        sorted[start..end].iter().for_each(|&(_, i)| f(i, avg));
        start = end;
    }
}

/// Numbers the scratch files of this process.
static SCRATCH: AtomicU64 = AtomicU64::new(0);

/// The scratch file of [`ranks`]: made new in the folder, removed when dropped.
struct Scratch {
    path: PathBuf,
    file: Option<BufWriter<File>>,
    /// Bytes written.
    len: u64,
}

impl Scratch {
    /// A new empty file in `dir`.
    fn create(dir: &Path) -> io::Result<Scratch> {
        loop {
            let name =
                format!(".ranks-{}-{}.tmp", std::process::id(), SCRATCH.fetch_add(1, Ordering::Relaxed));
            let path = dir.join(name);
            match OpenOptions::new().read(true).write(true).create_new(true).open(&path) {
                Ok(f) => {
                    return Ok(Scratch { path, file: Some(BufWriter::with_capacity(1 << 16, f)), len: 0 });
                }
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(e),
            }
        }
    }

    /// Appends the record (position, rank).
    #[inline]
    fn record(&mut self, pos: u64, rank: f64) -> io::Result<()> {
        let mut r = [0u8; RECORD];
        r[..8].copy_from_slice(&pos.to_le_bytes());
        r[8..].copy_from_slice(&rank.to_bits().to_le_bytes());
        self.len += RECORD as u64;
        self.file.as_mut().expect("open").write_all(&r)
    }

    /// The file, everything written, to read.
    fn reader(&mut self) -> io::Result<&mut File> {
        let w = self.file.as_mut().expect("open");
        w.flush()?;
        Ok(w.get_mut())
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        drop(self.file.take());
        let _ = std::fs::remove_file(&self.path);
    }
}

/// A run of records in the scratch file, sorted by position, read in buffered pieces.
struct Run {
    next: u64,
    end: u64,
    buf: Vec<u8>,
    at: usize,
    piece: usize,
}

impl Run {
    /// The next record, if any.
    fn peek(&mut self, f: &mut File) -> io::Result<Option<(u64, f64)>> {
        if self.at == self.buf.len() {
            if self.next == self.end {
                return Ok(None);
            }
            let len = (self.end - self.next).min(self.piece as u64) as usize;
            self.buf.resize(len, 0);
            f.seek(SeekFrom::Start(self.next))?;
            f.read_exact(&mut self.buf)?;
            self.next += len as u64;
            self.at = 0;
        }
        let r = &self.buf[self.at..self.at + RECORD];
        let pos = u64::from_le_bytes(r[..8].try_into().expect("8 bytes"));
        let rank = f64::from_bits(u64::from_le_bytes(r[8..].try_into().expect("8 bytes")));
        Ok(Some((pos, rank)))
    }
}

/// A bucket of keys to rank.
struct Bucket {
    prefix: u64,
    offset: u64,
    count: u64,
    kind: Kind,
}

/// How [`ranks_with`] ranks a bucket.
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    /// By the next digit's histogram.
    Refine,
    /// Collected and sorted.
    Gather,
    /// A single key: every value has this rank.
    Stream(f64),
}

/// What a pass of [`ranks_with`] does with the keys of a bucket.
#[derive(Clone, Copy)]
enum Act {
    Refine(usize),
    Gather,
    Stream(f64),
}

/// [`ranks`] holding at most `budget` values at once.
fn ranks_with(
    pass: Pass<'_>,
    n: u64,
    scratch: &Path,
    sink: &mut dyn FnMut(f64),
    budget: usize,
) -> io::Result<()> {
    assert!(budget >= 1 && budget as u64 <= 1 << 32);
    if n == 0 {
        return Ok(());
    }
    if n <= budget as u64 {
        let mut pairs: Vec<(u64, u32)> = Vec::with_capacity(n as usize);
        let mut seen = 0u64;
        pass(&mut |v| {
            if seen < n {
                pairs.push((rank_key(v), seen as u32));
            }
            seen += 1;
        });
        assert_eq!(seen, n, "a pass yielded other than n values");
        pairs.sort_unstable_by_key(|p| p.0);
        let mut r = vec![0.0; n as usize];
        tie_ranks(&pairs, 0, |i, avg| r[i as usize] = avg);
        drop(pairs);
        r.into_iter().for_each(sink);
        return Ok(());
    }
    let mut file = Scratch::create(scratch)?;
    // Byte ranges of the runs of records, each sorted by position.
    let mut runs: Vec<(u64, u64)> = Vec::new();
    let mut open = vec![Bucket { prefix: 0, offset: 0, count: n, kind: Kind::Refine }];
    let mut level = 0;
    while !open.is_empty() {
        open.sort_unstable_by_key(|b| b.prefix);
        let refine: Vec<&Bucket> = open.iter().filter(|b| b.kind == Kind::Refine).collect();
        let streams: Vec<&Bucket> = open.iter().filter(|b| matches!(b.kind, Kind::Stream(_))).collect();
        // Gathered buckets packed into chunks of at most the budget, first fit by decreasing
        // count (so at most one chunk is half full or less), each chunk in key order.
        let mut gather: Vec<&Bucket> = open.iter().filter(|b| b.kind == Kind::Gather).collect();
        gather.sort_by_key(|b| std::cmp::Reverse(b.count));
        let mut chunks: Vec<(u64, Vec<&Bucket>)> = Vec::new();
        for b in gather {
            match chunks.iter_mut().find(|c| c.0 >= b.count) {
                Some(c) => {
                    c.0 -= b.count;
                    c.1.push(b);
                }
                None => chunks.push((budget as u64 - b.count, vec![b])),
            }
        }
        let chunks: Vec<Vec<&Bucket>> = chunks
            .into_iter()
            .map(|(_, mut c)| {
                c.sort_unstable_by_key(|b| b.prefix);
                c
            })
            .collect();
        let passes =
            refine.len().div_ceil(HISTOGRAMS).max(chunks.len()).max(usize::from(!streams.is_empty()));
        let mut next = Vec::new();
        let mut groups = refine.chunks(HISTOGRAMS);
        for p in 0..passes {
            let group = groups.next().unwrap_or(&[]);
            let chunk = chunks.get(p).map_or(&[][..], |c| &c[..]);
            let mut entries: Vec<(u64, Act)> =
                group.iter().enumerate().map(|(j, b)| (b.prefix, Act::Refine(j))).collect();
            entries.extend(chunk.iter().map(|b| (b.prefix, Act::Gather)));
            if p == 0 {
                entries.extend(streams.iter().map(|b| match b.kind {
                    Kind::Stream(r) => (b.prefix, Act::Stream(r)),
                    _ => unreachable!("a stream"),
                }));
            }
            let lookup = Lookup::new(level, entries);
            let mut hist = Histograms::new(group.len());
            let cap = chunk.iter().map(|b| b.count as usize).sum::<usize>();
            let mut pairs: Vec<(u64, u32)> = Vec::with_capacity(cap);
            let mut positions: Vec<u64> = Vec::with_capacity(cap);
            let (mut seen, mut over, mut failed) = (0u64, false, None);
            let start = file.len;
            pass(&mut |v| {
                let pos = seen;
                seen += 1;
                let k = rank_key(v);
                match lookup.find(k) {
                    Some(Act::Refine(j)) => hist.add(j, k, level),
                    Some(Act::Gather) if pairs.len() < cap => {
                        pairs.push((k, pairs.len() as u32));
                        positions.push(pos);
                    }
                    Some(Act::Gather) => over = true,
                    Some(Act::Stream(r)) => {
                        if failed.is_none()
                            && let Err(e) = file.record(pos, r)
                        {
                            failed = Some(e);
                        }
                    }
                    None => {}
                }
            });
            if let Some(e) = failed {
                return Err(e);
            }
            assert!(
                seen == n && !over && pairs.len() == cap,
                "a pass yielded other values than the one before"
            );
            if file.len > start {
                runs.push((start, file.len));
            }
            if cap > 0 {
                pairs.sort_unstable_by_key(|p| p.0);
                let mut rank = vec![0.0; cap];
                let mut base = 0;
                for b in chunk {
                    let c = b.count as usize;
                    tie_ranks(&pairs[base..base + c], b.offset, |i, avg| rank[i as usize] = avg);
                    base += c;
                }
                drop(pairs);
                let start = file.len;
                for (&pos, &r) in positions.iter().zip(&rank) {
                    file.record(pos, r)?;
                }
                runs.push((start, file.len));
            }
            for (j, b) in group.iter().enumerate() {
                hist.split(j, b.prefix, level, b.offset, b.count, |prefix, offset, count, one| {
                    let kind = if one.is_some() {
                        Kind::Stream((2 * offset + count + 1) as f64 / 2.0)
                    } else if count <= budget as u64 {
                        Kind::Gather
                    } else {
                        Kind::Refine
                    };
                    next.push(Bucket { prefix, offset, count, kind });
                });
            }
        }
        open = next;
        level += DIGIT;
    }
    // Deliver in sample order, a block of positions at a time.
    let f = file.reader()?;
    let piece = (budget / runs.len().max(1)).clamp(64, 8192) * RECORD;
    let mut runs: Vec<Run> =
        runs.into_iter().map(|(next, end)| Run { next, end, buf: Vec::new(), at: 0, piece }).collect();
    let mut block = Vec::with_capacity(budget);
    let mut first = 0u64;
    while first < n {
        let len = (n - first).min(budget as u64) as usize;
        block.clear();
        block.resize(len, f64::NAN);
        let mut filled = 0;
        for run in &mut runs {
            while let Some((pos, r)) = run.peek(f)? {
                if pos >= first + len as u64 {
                    break;
                }
                assert!(pos >= first, "a run out of position order");
                block[(pos - first) as usize] = r;
                filled += 1;
                run.at += RECORD;
            }
        }
        assert_eq!(filled, len, "every position ranked once");
        block.iter().for_each(|&r| sink(r));
        first += len as u64;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::StandardNormal;
    use std::sync::atomic::AtomicUsize;

    /// The in-memory reference (`stats::ranks`).
    fn ranks_ref(x: &[f64]) -> Vec<f64> {
        let mut idx: Vec<usize> = (0..x.len()).collect();
        idx.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
        let mut r = vec![0.0; x.len()];
        let mut start = 0;
        while start < idx.len() {
            let mut end = start + 1;
            while end < idx.len() && x[idx[end]] == x[idx[start]] {
                end += 1;
            }
            let avg = (start + end + 1) as f64 / 2.0;
            idx[start..end].iter().for_each(|&i| r[i] = avg);
            start = end;
        }
        r
    }

    /// The sorted population at `at`.
    fn select_ref(x: &[f64], at: &[u64]) -> Vec<f64> {
        let mut v = x.to_vec();
        v.sort_by(f64::total_cmp);
        at.iter().map(|&k| v[k as usize]).collect()
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// A scratch folder of its own, removed when dropped.
    struct Dir(PathBuf);

    impl Dir {
        fn new(name: &str) -> Dir {
            let d = std::env::temp_dir().join(format!("select-test-{}-{name}", std::process::id()));
            let _ = std::fs::remove_dir_all(&d);
            std::fs::create_dir_all(&d).unwrap();
            Dir(d)
        }

        fn is_empty(&self) -> bool {
            std::fs::read_dir(&self.0).unwrap().next().is_none()
        }
    }

    impl Drop for Dir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    /// `order_statistics_with` and `ranks_with` on `x`, and how many passes each took.
    fn run(x: &[f64], at: &[u64], budget: usize, dir: &Dir) -> (Vec<f64>, usize, Vec<f64>, usize) {
        let calls = AtomicUsize::new(0);
        let pass = |f: &mut dyn FnMut(f64)| {
            calls.fetch_add(1, Ordering::Relaxed);
            x.iter().for_each(|&v| f(v));
        };
        let os = order_statistics_with(&pass, x.len() as u64, at, budget);
        let os_passes = calls.swap(0, Ordering::Relaxed);
        let mut r = Vec::new();
        ranks_with(&pass, x.len() as u64, &dir.0, &mut |v| r.push(v), budget).unwrap();
        assert!(dir.is_empty(), "the scratch file is removed");
        (os, os_passes, r, calls.load(Ordering::Relaxed))
    }

    /// Checks both against the references on `x` at every budget of `budgets`: all positions
    /// shuffled with repeats for the order statistics.
    fn check(name: &str, x: &[f64], budgets: &[usize]) {
        let dir = Dir::new(name);
        let mut rng = ChaCha8Rng::seed_from_u64(x.len() as u64);
        let n = x.len() as u64;
        let mut at: Vec<u64> = (0..n).chain((0..n / 3 + 1).map(|_| rng.random_range(0..n))).collect();
        for i in (1..at.len()).rev() {
            at.swap(i, rng.random_range(0..=i));
        }
        let (want_os, want_r) = (bits(&select_ref(x, &at)), bits(&ranks_ref(x)));
        for &b in budgets {
            let (os, _, r, _) = run(x, &at, b, &dir);
            assert_eq!(bits(&os), want_os, "{name}: order statistics, budget {b}");
            assert_eq!(bits(&r), want_r, "{name}: ranks, budget {b}");
        }
    }

    const BUDGETS: [usize; 6] = [1, 3, 16, 64, 1000, BUDGET];

    fn normals(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|_| rng.sample(StandardNormal)).collect()
    }

    #[test]
    fn keys_order_as_total_cmp_and_map_back() {
        let mut v = vec![f64::NEG_INFINITY, -f64::MAX, -1.0, -f64::MIN_POSITIVE, -5e-324, -0.0, 0.0, 5e-324];
        v.extend([f64::MIN_POSITIVE, 1.0, f64::MAX, f64::INFINITY]);
        for w in v.windows(2) {
            assert!(key(w[0]) < key(w[1]), "{} {}", w[0], w[1]);
        }
        for &x in &v {
            assert_eq!(value(key(x)).to_bits(), x.to_bits());
        }
        assert_eq!(rank_key(-0.0), rank_key(0.0));
    }

    #[test]
    fn random_normals_match_the_references() {
        check("normals", &normals(3000, 1), &BUDGETS);
    }

    #[test]
    fn heavy_ties_and_all_equal_match_the_references() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let set = [-1.5, 0.0, 2.0, 3.25, 1e300];
        let ties: Vec<f64> = (0..2500).map(|_| set[rng.random_range(0..5)]).collect();
        check("ties", &ties, &BUDGETS);
        check("equal", &[0.75; 1500], &BUDGETS);
    }

    #[test]
    fn signed_zeros_tie_for_ranks_and_sort_apart_for_order_statistics() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let set = [-0.0, 0.0, -0.0, 1.0, -1.0];
        let x: Vec<f64> = (0..2000).map(|_| set[rng.random_range(0..5)]).collect();
        check("zeros", &x, &BUDGETS);
        // Only zeros: one tie for ranks, two keys for order statistics.
        let z: Vec<f64> = (0..1200).map(|i| if i % 3 == 0 { 0.0 } else { -0.0 }).collect();
        check("only-zeros", &z, &BUDGETS);
        assert!(ranks_ref(&z).iter().all(|&r| r == 600.5));
    }

    #[test]
    fn infinities_extremes_and_subnormals_match_the_references() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let special = [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            -f64::MAX,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            1e-310,
            -2.5e-320,
            1e-300,
            -1e300,
            0.0,
            -0.0,
        ];
        let x: Vec<f64> = (0..3000)
            .map(|_| match rng.random_range(0..3) {
                0 => special[rng.random_range(0..special.len())],
                1 => {
                    f64::from_bits(rng.random_range(0..(1u64 << 52))) * if rng.random() { 1.0 } else { -1.0 }
                }
                _ => f64::from_bits(
                    rng.random::<u64>() & !(0x7ff << 52) | (rng.random_range(0..0x7ffu64) << 52),
                ),
            })
            .collect();
        assert!(x.iter().all(|v| !v.is_nan()));
        check("special", &x, &BUDGETS);
    }

    #[test]
    fn values_within_a_few_ulps_are_refined_to_the_low_bits() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let x: Vec<f64> =
            (0..3000).map(|_| f64::from_bits(1.0f64.to_bits() + rng.random_range(0..7u64))).collect();
        check("ulps", &x, &BUDGETS);
        // Straddling a digit boundary of the low 16 bits, and negative.
        let base = (-3.0f64).to_bits() & !0xffff;
        let y: Vec<f64> =
            (0..3000).map(|_| f64::from_bits(base + rng.random_range(0..5u64) * 0x8000 - 2)).collect();
        check("ulps-neg", &y, &BUDGETS);
    }

    #[test]
    fn tiny_populations_match_the_references() {
        check("one", &[-2.0], &BUDGETS);
        check("two", &[3.0, -0.0], &BUDGETS);
        check("two-equal", &[0.0, -0.0], &BUDGETS);
        let dir = Dir::new("empty");
        let (os, _, r, passes) = run(&[], &[], 1, &dir);
        assert!(os.is_empty() && r.is_empty() && passes == 0);
    }

    #[test]
    fn thousands_of_positions_share_the_passes() {
        let x = normals(20_000, 6);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let at: Vec<u64> = (0..5000).map(|_| rng.random_range(0..20_000)).collect();
        let want = bits(&select_ref(&x, &at));
        let dir = Dir::new("thousands");
        for b in [16, 1000] {
            let (os, passes, _, _) = run(&x, &at, b, &dir);
            assert_eq!(bits(&os), want, "budget {b}");
            // Four rounds at most, each ⌈buckets / 64⌉ passes: buckets ≤ positions.
            assert!(passes <= 4 * 5000usize.div_ceil(HISTOGRAMS), "budget {b}: {passes} passes");
        }
        // Every 20th order statistic, as an empirical CDF chart draws.
        let cdf: Vec<u64> = (0..1000).map(|i| i * 20).collect();
        let (os, passes, _, _) = run(&x, &cdf, 1000, &dir);
        assert_eq!(bits(&os), bits(&select_ref(&x, &cdf)));
        assert!(passes <= 12, "{passes} passes");
    }

    #[test]
    fn passes_are_bounded() {
        let dir = Dir::new("passes");
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let ulps: Vec<f64> =
            (0..10_000).map(|_| f64::from_bits(1.0f64.to_bits() + rng.random_range(0..40u64))).collect();
        for x in [normals(10_000, 9), ulps, vec![2.0; 10_000]] {
            for b in [4, 16, 64] {
                for k in [0, 4321, 9999] {
                    let (os, passes, _, _) = run(&x, &[k], b, &dir);
                    assert_eq!(bits(&os), bits(&select_ref(&x, &[k])));
                    assert!(passes <= 4, "one position, budget {b}: {passes} passes");
                }
                // Up to 64 positions share the histogram passes too.
                let at: Vec<u64> = (0..64).map(|i| i * 150).collect();
                let (_, passes, r, rank_passes) = run(&x, &at, b, &dir);
                assert!(passes <= 4, "64 positions, budget {b}: {passes} passes");
                assert_eq!(bits(&r), bits(&ranks_ref(&x)));
                // Ranks: the chunks (consecutive buckets, two of them hold more than b), and
                // the histograms, 64 a pass, in four rounds.
                let bound = 2 * 10_000 / b + 4 + 4 * (10_000 / b).div_ceil(HISTOGRAMS);
                assert!(rank_passes <= bound, "ranks, budget {b}: {rank_passes} passes > {bound}");
            }
        }
        // All equal above the budget: a histogram pass finds one key, a pass streams its positions.
        let (_, passes, _, rank_passes) = run(&[2.0; 10_000], &[5], 16, &dir);
        assert_eq!((passes, rank_passes), (1, 2));
        // Within the budget: one pass each.
        let (_, passes, _, rank_passes) = run(&normals(1000, 10), &[5, 7], 1000, &dir);
        assert_eq!((passes, rank_passes), (1, 1));
    }

    #[test]
    #[should_panic(expected = "not below")]
    fn a_position_beyond_the_population_panics() {
        let x = [1.0, 2.0];
        order_statistics(&|f: &mut dyn FnMut(f64)| x.iter().for_each(|&v| f(v)), 2, &[2]);
    }

    #[test]
    fn a_broken_pass_panics_and_leaves_no_file() {
        let dir = Dir::new("broken");
        let x = normals(100, 11);
        let calls = AtomicUsize::new(0);
        // The second pass yields one value fewer.
        let pass = |f: &mut dyn FnMut(f64)| {
            let c = calls.fetch_add(1, Ordering::Relaxed);
            x[..100 - c.min(1)].iter().for_each(|&v| f(v));
        };
        let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            ranks_with(&pass, 100, &dir.0, &mut |_| {}, 16)
        }));
        assert!(caught.is_err());
        assert!(dir.is_empty(), "the scratch file is removed on a panic");
        let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            order_statistics_with(&pass, 100, &[3], 16)
        }));
        assert!(caught.is_err());
        let r = ranks_with(&pass, 100, &dir.0.join("missing"), &mut |_| {}, 16);
        assert!(r.is_err(), "no scratch folder: an error");
    }
}
