//! One algorithm over many states: per-item arguments of shape (len,) or (B, len), a pool of
//! [`Data`] workspaces, large batches split across threads (`GZMP_NUM_THREADS`), and errors
//! that name the item. Every item is computed alone by the same code whichever thread takes
//! it, so the results do not depend on the split.

use std::sync::Mutex;

use super::data::Data;
use super::model::Model;
use crate::error::{Error, Result};
use crate::invalid;

/// Batches of at least this many items are split across threads (a spawned thread may wait
/// a time slice for a core, so only batches worth a few milliseconds are).
pub const PARALLEL_FROM: usize = 4096;

/// Most arguments of one algorithm.
pub const MAX_ARGS: usize = 4;

/// One argument: one item (`batch` None) or `batch` items of `len` numbers each.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchArg {
    /// Row-major data.
    pub data: Vec<f64>,
    /// Items, None for a single one shared by the whole batch.
    pub batch: Option<usize>,
    /// Numbers per item.
    pub len: usize,
}

impl BatchArg {
    /// Item `b` (the single item whatever `b` when not batched).
    pub fn item(&self, b: usize) -> &[f64] {
        match self.batch {
            Some(_) => &self.data[b * self.len..(b + 1) * self.len],
            None => &self.data,
        }
    }
}

/// The common batch size of named arguments (None when none is batched); mismatches refused.
pub fn batch_size(args: &[(&str, &BatchArg)]) -> Result<Option<usize>> {
    let mut found: Option<(usize, &str)> = None;
    for (name, a) in args {
        if let Some(b) = a.batch {
            match found {
                Some((b0, n0)) if b0 != b => {
                    return Err(invalid!(
                        "batch sizes differ: {n0} has {b0} rows, {name} has {b}"
                    ))
                }
                _ => found = Some((b, name)),
            }
        }
    }
    Ok(found.map(|(b, _)| b))
}

/// Worker threads of a large batch: `GZMP_NUM_THREADS` when set to a positive integer (at
/// most 64), else the machine's parallelism (at most 8).
pub fn batch_threads() -> usize {
    std::env::var("GZMP_NUM_THREADS")
        .ok()
        .and_then(|s| s.trim().parse::<usize>().ok())
        .filter(|&n| n > 0)
        .map(|n| n.min(64))
        .unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map_or(1, |n| n.get())
                .min(8)
        })
}

/// Reusable workspaces of one model (kept up to 8).
#[derive(Debug, Default)]
pub struct DataPool {
    pool: Mutex<Vec<Data>>,
}

impl DataPool {
    /// A workspace for `model` (reused when one is free).
    pub fn take(&self, model: &Model) -> Data {
        let mut pool = self.pool.lock().unwrap_or_else(|e| e.into_inner());
        pool.pop()
            .filter(|d| d.fits(model))
            .unwrap_or_else(|| Data::new(model))
    }

    /// Returns a workspace.
    pub fn give(&self, data: Data) {
        let mut pool = self.pool.lock().unwrap_or_else(|e| e.into_inner());
        if pool.len() < 8 {
            pool.push(data);
        }
    }
}

/// Computes `f(model, data, item args, out)` for every item into `buffer`
/// (items × `item_len`), splitting batches of [`PARALLEL_FROM`] items or more across
/// [`batch_threads`]. A non-finite result is an error; errors of a batched call name the item
/// and the arguments.
pub fn evaluate<F>(
    model: &Model,
    pool: &DataPool,
    args: &[(&str, &BatchArg)],
    batch: Option<usize>,
    item_len: usize,
    buffer: &mut [f64],
    f: &F,
) -> Result<()>
where
    F: Fn(&Model, &mut Data, &[&[f64]], &mut [f64]) -> Result<()> + Send + Sync,
{
    if args.len() > MAX_ARGS {
        return Err(Error::Internal(format!(
            "a batched algorithm takes at most {MAX_ARGS} arguments"
        )));
    }
    let items = batch.unwrap_or(1);
    let n_args = args.len();
    let work = |first: usize, buffer: &mut [f64], data: &mut Data| -> Result<()> {
        let mut views: [&[f64]; MAX_ARGS] = [&[]; MAX_ARGS];
        for (k, chunk) in buffer.chunks_exact_mut(item_len.max(1)).enumerate() {
            let b = first + k;
            for (j, (_, a)) in args.iter().enumerate() {
                views[j] = a.item(b);
            }
            f(model, data, &views[..n_args], chunk)
                .and_then(|()| {
                    if chunk.iter().all(|x| x.is_finite()) {
                        Ok(())
                    } else {
                        Err(Error::InvalidArgument(
                            "the result overflowed to a non-finite value (inputs too large?)"
                                .into(),
                        ))
                    }
                })
                .map_err(|e| match (e, batch) {
                    (Error::InvalidArgument(m), Some(_)) => {
                        let names: Vec<&str> = args.iter().map(|(n, _)| *n).collect();
                        Error::InvalidArgument(format!(
                            "item {b} of the batch ({}): {m}",
                            names.join(", ")
                        ))
                    }
                    (e, _) => e,
                })?;
        }
        Ok(())
    };
    let threads = if items >= PARALLEL_FROM {
        batch_threads()
    } else {
        1
    };
    if threads == 1 {
        let mut data = pool.take(model);
        let r = work(0, buffer, &mut data);
        pool.give(data);
        return r;
    }
    let per = items.div_ceil(threads);
    let mut datas: Vec<Data> = (0..threads).map(|_| pool.take(model)).collect();
    let r = std::thread::scope(|scope| {
        let handles: Vec<_> = buffer
            .chunks_mut((per * item_len).max(1))
            .zip(datas.iter_mut())
            .enumerate()
            .map(|(t, (chunk, data))| scope.spawn(move || work(t * per, chunk, data)))
            .collect();
        let mut result = Ok(());
        for h in handles {
            let r = h
                .join()
                .unwrap_or_else(|_| Err(Error::Internal("a batch worker thread panicked".into())));
            if result.is_ok() {
                result = r;
            }
        }
        result
    });
    for d in datas {
        pool.give(d);
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::centroidal::com_at;
    use crate::dynamics::configuration::{random_configuration, SplitMix64};
    use crate::robot::testing::biped12_model;

    #[test]
    fn a_split_batch_equals_item_by_item() {
        let model = biped12_model();
        let mut rng = SplitMix64::new(7);
        let n = PARALLEL_FROM + 3;
        let q: Vec<f64> = (0..n)
            .flat_map(|_| random_configuration(&model, &mut rng))
            .collect();
        let arg = BatchArg {
            data: q.clone(),
            batch: Some(n),
            len: model.nq,
        };
        let pool = DataPool::default();
        let com = |m: &Model, d: &mut Data, a: &[&[f64]], out: &mut [f64]| -> Result<()> {
            out.copy_from_slice(com_at(m, d, a[0]).as_slice());
            Ok(())
        };
        let mut split = vec![0.0; 3 * n];
        evaluate(&model, &pool, &[("q", &arg)], Some(n), 3, &mut split, &com).unwrap();
        let mut data = Data::new(&model);
        for b in 0..n {
            let c = com_at(&model, &mut data, arg.item(b));
            assert_eq!(&split[3 * b..3 * b + 3], c.as_slice(), "item {b}");
        }
    }

    #[test]
    fn errors_name_the_item_and_mismatched_batches_are_refused() {
        let model = biped12_model();
        let pool = DataPool::default();
        let arg = BatchArg {
            data: vec![0.0; 2 * model.nq],
            batch: Some(2),
            len: model.nq,
        };
        let bad = |_: &Model, _: &mut Data, a: &[&[f64]], out: &mut [f64]| -> Result<()> {
            out[0] = 1.0 / a[0][0]; // item 1 has q[0] = 0 → inf
            Ok(())
        };
        let mut arg1 = arg.clone();
        arg1.data[0] = 1.0;
        let mut out = vec![0.0; 2];
        let e = evaluate(&model, &pool, &[("q", &arg1)], Some(2), 1, &mut out, &bad).unwrap_err();
        assert!(e.to_string().contains("item 1 of the batch (q)"), "{e}");
        let other = BatchArg {
            batch: Some(3),
            ..arg.clone()
        };
        let e = batch_size(&[("q", &arg), ("v", &other)]).unwrap_err();
        assert!(e.to_string().contains("batch sizes differ"), "{e}");
    }
}
