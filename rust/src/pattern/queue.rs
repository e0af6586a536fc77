//! The preview queue: future ZMP references p_d and known output offsets d, one 2-D sample per
//! period, starting at the sample the next `step` consumes.
//!
//! Past its last sample the queue reads as that sample held (as the batch `run` holds p_d
//! past N). The preview kernel wants the window p̃(k+1..=k+N_L), p̃ = p_d − d, as one
//! contiguous slice per axis; the queue keeps p̃_x and p̃_y in their own buffers and pads
//! them with the held value on demand, so a window costs no copy in the common case.

use crate::error::{Error, Result};
use crate::invalid;

/// Future references and offsets. Indices are relative to the current sample (0 = next step).
#[derive(Debug, Clone, Default)]
pub struct PreviewQueue {
    reference: Vec<[f64; 2]>,
    offset: Vec<[f64; 2]>,
    /// p̃ = p_d − d per axis, possibly longer than `reference` (held padding).
    effective: [Vec<f64>; 2],
    /// Absolute index of the current sample in the buffers.
    head: usize,
    /// `effective[reference.len()..padded_to]` already holds the held last sample.
    padded_to: usize,
}

/// Rejects a non-finite sample, naming where it is.
fn check_finite(what: &str, index: usize, v: &[f64; 2]) -> Result<()> {
    if v[0].is_finite() && v[1].is_finite() {
        Ok(())
    } else {
        Err(invalid!(
            "{what}[{index}] = ({}, {}) is not finite",
            v[0],
            v[1]
        ))
    }
}

/// Rejects the first non-finite sample of `rows`, naming it. The common path is one
/// vectorized multiply-add a value: 0·x is NaN exactly when x is not finite, and NaN
/// survives the sums.
fn check_all_finite(what: &str, rows: &[[f64; 2]]) -> Result<()> {
    let values = rows.as_flattened();
    let mut acc = [0.0; 8];
    let mut chunks = values.chunks_exact(8);
    for chunk in &mut chunks {
        for (a, &x) in acc.iter_mut().zip(chunk) {
            *a += 0.0 * x;
        }
    }
    for (a, &x) in acc.iter_mut().zip(chunks.remainder()) {
        *a += 0.0 * x;
    }
    if acc.iter().sum::<f64>() == 0.0 {
        return Ok(());
    }
    rows.iter()
        .enumerate()
        .try_for_each(|(i, v)| check_finite(what, i, v))
}

impl PreviewQueue {
    /// An empty queue.
    pub fn new() -> Self {
        Self::default()
    }

    /// Samples waiting, including the current one.
    pub fn len(&self) -> usize {
        self.reference.len() - self.head
    }

    /// True when no sample is waiting.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Drops everything.
    pub fn clear(&mut self) {
        self.reference.clear();
        self.offset.clear();
        self.effective.iter_mut().for_each(Vec::clear);
        self.head = 0;
        self.padded_to = 0;
    }

    /// Validates a block of references and offsets (same length, finite).
    pub fn check(reference: &[[f64; 2]], offset: Option<&[[f64; 2]]>) -> Result<()> {
        if let Some(d) = offset {
            if d.len() != reference.len() {
                return Err(invalid!(
                    "zmp_offset must have as many samples as zmp_ref: {} vs {}",
                    d.len(),
                    reference.len()
                ));
            }
            check_all_finite("zmp_offset", d)?;
        }
        check_all_finite("zmp_ref", reference)
    }

    /// Writes samples starting `ahead` samples after the current one, overwriting what is
    /// there and appending the rest. `ahead` may not leave a gap (≤ `len()`). Nothing is
    /// written when the input is invalid.
    pub fn write(
        &mut self,
        ahead: usize,
        reference: &[[f64; 2]],
        offset: Option<&[[f64; 2]]>,
    ) -> Result<()> {
        Self::check(reference, offset)?;
        if ahead > self.len() {
            return Err(invalid!(
                "cannot write {ahead} samples ahead: only {} are queued (no gaps allowed)",
                self.len()
            ));
        }
        self.compact();
        let start = self.head + ahead;
        let end = start + reference.len();
        if end > self.reference.len() {
            self.reference.resize(end, [0.0; 2]);
            self.offset.resize(end, [0.0; 2]);
        }
        for e in &mut self.effective {
            if e.len() < end {
                e.resize(end, 0.0);
            }
        }
        for (i, p) in reference.iter().enumerate() {
            let d = offset.map_or([0.0; 2], |d| d[i]);
            let at = start + i;
            self.reference[at] = *p;
            self.offset[at] = d;
            for axis in 0..2 {
                self.effective[axis][at] = p[axis] - d[axis];
            }
        }
        self.padded_to = self.reference.len();
        Ok(())
    }

    /// Keeps only the first `keep` samples (from the current one); drops the rest.
    pub fn truncate(&mut self, keep: usize) {
        let end = self.head.saturating_add(keep).min(self.reference.len());
        self.reference.truncate(end);
        self.offset.truncate(end);
        self.effective.iter_mut().for_each(|e| e.truncate(end));
        self.padded_to = self.reference.len();
    }

    /// Reference and offset of the sample `ahead` samples from now, held past the end.
    /// `None` when the queue is empty.
    pub fn get(&self, ahead: usize) -> Option<([f64; 2], [f64; 2])> {
        let last = self.reference.len().checked_sub(1)?;
        if self.head > last {
            return None;
        }
        let at = (self.head + ahead).min(last);
        Some((self.reference[at], self.offset[at]))
    }

    /// The window p̃(k+1..=k+n) as (x, y) slices of length n, padded with the held last
    /// sample. Fails on an empty queue.
    pub fn window(&mut self, n: usize) -> Result<(&[f64], &[f64])> {
        let real_end = self.reference.len();
        if self.head >= real_end {
            return Err(Error::EmptyQueue("the preview queue is empty".into()));
        }
        let start = self.head + 1;
        let needed = start + n;
        if needed > self.padded_to.max(real_end) {
            let from = self.padded_to.max(real_end);
            for e in &mut self.effective {
                let hold = e[real_end - 1];
                if e.len() < needed {
                    e.resize(needed, hold);
                }
                e[from..needed].fill(hold);
            }
            self.padded_to = needed;
        }
        let [ex, ey] = &self.effective;
        Ok((&ex[start..needed], &ey[start..needed]))
    }

    /// Consumes the current sample.
    pub fn pop(&mut self) {
        if self.head < self.reference.len() {
            self.head += 1;
        }
    }

    /// Moves the live part to the front once the consumed prefix dominates.
    fn compact(&mut self) {
        if self.head > 1024 && self.head * 2 > self.reference.len() {
            let head = self.head;
            self.reference.drain(..head);
            self.offset.drain(..head);
            for e in &mut self.effective {
                let cut = head.min(e.len());
                e.drain(..cut);
            }
            self.padded_to = self.padded_to.saturating_sub(head);
            self.head = 0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_holds_the_last_sample_and_later_writes_replace_the_padding() {
        let mut q = PreviewQueue::new();
        q.write(0, &[[1.0, 1.0], [2.0, 2.0]], None).unwrap();
        assert_eq!(q.window(3).unwrap(), (&[2.0; 3][..], &[2.0; 3][..]));
        q.write(2, &[[3.0, 3.0]], Some(&[[0.5, 0.0]])).unwrap();
        assert_eq!(
            q.window(3).unwrap(),
            (&[2.0, 2.5, 2.5][..], &[2.0, 3.0, 3.0][..])
        );
        q.write(1, &[[9.0, 8.0]], None).unwrap();
        assert_eq!(q.window(2).unwrap(), (&[9.0, 2.5][..], &[8.0, 3.0][..]));
        q.pop();
        assert_eq!(q.get(0).unwrap().0, [9.0, 8.0]);
        assert_eq!(q.get(5).unwrap(), ([3.0, 3.0], [0.5, 0.0]));
        q.truncate(1);
        assert_eq!(q.len(), 1);
    }

    #[test]
    fn invalid_writes_change_nothing() {
        let mut q = PreviewQueue::new();
        q.write(0, &[[1.0, 1.0]], None).unwrap();
        assert!(q.write(0, &[[f64::NAN, 0.0]], None).is_err());
        assert!(q.write(2, &[[0.0, 0.0]], None).is_err());
        assert_eq!(q.get(0).unwrap().0, [1.0, 1.0]);
        assert_eq!(q.len(), 1);
    }
}
