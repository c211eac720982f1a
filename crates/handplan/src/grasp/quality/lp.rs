//! A small dense two-phase simplex for the force-closure and holding LPs (tens of rows and
//! columns): one tableau, allocated once per solve.
//!
//! `maximise c . x` subject to `A_eq x = b_eq`, `A_le x <= b_le` (with `b_le >= 0`), `x >= 0`.
//! Phase 1 minimises the sum of one artificial variable per equality row; artificials still basic
//! (at zero) afterwards are pivoted out, or their row is redundant. Pricing is Dantzig's (most
//! negative reduced cost) until a run of degenerate pivots, then Bland's rule (lowest index
//! entering and leaving), which cannot cycle; the pivot count is bounded all the same. The
//! callers scale their data to order one, so the tolerances are absolute.

/// A reduced cost below `-COST_TOLERANCE` can improve the objective.
const COST_TOLERANCE: f64 = 1e-10;

/// Smallest pivot element accepted in the ratio test.
const PIVOT_TOLERANCE: f64 = 1e-10;

/// Phase 1 ends feasible when the artificials sum to less than this.
const FEASIBILITY_TOLERANCE: f64 = 1e-9;

/// Degenerate pivots in a row before Bland's rule takes over.
const DEGENERATE_RUN: usize = 32;

/// A linear program in the form above; matrices row-major, `variables` columns.
pub(crate) struct LinearProgram<'a> {
    pub variables: usize,
    pub objective: &'a [f64],
    pub equalities: &'a [f64],
    pub equality_rhs: &'a [f64],
    pub upper_rows: &'a [f64],
    pub upper_rhs: &'a [f64],
}

/// What the simplex found.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum LpOutcome {
    Optimal { x: Vec<f64>, value: f64 },
    Infeasible,
    Unbounded,
}

/// The pivot limit was reached (not expected: Bland's rule terminates; it guards rounding).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LpStalled {
    pub pivots: usize,
}

struct Tableau {
    data: Vec<f64>,
    width: usize,
    rows: usize,
    basis: Vec<usize>,
    pivots: usize,
    limit: usize,
}

impl Tableau {
    fn at(&self, r: usize, c: usize) -> f64 {
        self.data[r * self.width + c]
    }

    fn rhs(&self, r: usize) -> f64 {
        self.at(r, self.width - 1)
    }

    /// The objective row is the last (`rows`).
    fn cost(&self, c: usize) -> f64 {
        self.at(self.rows, c)
    }

    fn pivot(&mut self, row: usize, column: usize) {
        let w = self.width;
        let p = self.data[row * w + column];
        for c in 0..w {
            self.data[row * w + c] /= p;
        }
        self.data[row * w + column] = 1.0;
        for r in 0..=self.rows {
            if r == row {
                continue;
            }
            let factor = self.data[r * w + column];
            if factor == 0.0 {
                continue;
            }
            for c in 0..w {
                self.data[r * w + c] -= factor * self.data[row * w + c];
            }
            self.data[r * w + column] = 0.0;
        }
        self.basis[row] = column;
        self.pivots += 1;
    }

    /// Simplex iterations on the objective row with entering columns `< enter_limit`.
    /// `Ok(true)` at an optimum, `Ok(false)` if unbounded.
    fn optimise(&mut self, enter_limit: usize) -> Result<bool, LpStalled> {
        let mut degenerate = 0;
        loop {
            if self.pivots >= self.limit {
                return Err(LpStalled {
                    pivots: self.pivots,
                });
            }
            let bland = degenerate >= DEGENERATE_RUN;
            let mut entering = None;
            let mut most = -COST_TOLERANCE;
            for c in 0..enter_limit {
                let cost = self.cost(c);
                if cost < most {
                    entering = Some(c);
                    if bland {
                        break;
                    }
                    most = cost;
                }
            }
            let Some(e) = entering else {
                return Ok(true);
            };
            let mut leaving: Option<(usize, f64)> = None;
            for r in 0..self.rows {
                let a = self.at(r, e);
                if a <= PIVOT_TOLERANCE {
                    continue;
                }
                let ratio = self.rhs(r).max(0.0) / a;
                leaving = match leaving {
                    None => Some((r, ratio)),
                    Some((best, best_ratio)) => {
                        let tie = (ratio - best_ratio).abs() <= 1e-12 * (1.0 + best_ratio);
                        let better = if tie {
                            if bland {
                                self.basis[r] < self.basis[best]
                            } else {
                                a > self.at(best, e)
                            }
                        } else {
                            ratio < best_ratio
                        };
                        if better {
                            Some((r, ratio))
                        } else {
                            Some((best, best_ratio))
                        }
                    }
                };
            }
            let Some((r, ratio)) = leaving else {
                return Ok(false);
            };
            if ratio <= 1e-14 {
                degenerate += 1;
            } else {
                degenerate = 0;
            }
            self.pivot(r, e);
        }
    }
}

/// Solves `lp`. Inconsistent slice lengths or a negative `b_le` give `Infeasible`.
pub(crate) fn maximise(lp: &LinearProgram) -> Result<LpOutcome, LpStalled> {
    let n = lp.variables;
    let m_eq = lp.equality_rhs.len();
    let m_le = lp.upper_rhs.len();
    if lp.objective.len() != n
        || lp.equalities.len() != m_eq * n
        || lp.upper_rows.len() != m_le * n
        || lp.upper_rhs.iter().any(|&b| b.is_nan() || b < 0.0)
    {
        return Ok(LpOutcome::Infeasible);
    }
    let rows = m_eq + m_le;
    // Columns: variables, slacks, artificials, right-hand side.
    let artificial = n + m_le;
    let width = n + m_le + m_eq + 1;
    let mut t = Tableau {
        data: vec![0.0; (rows + 1) * width],
        width,
        rows,
        basis: vec![0; rows],
        pivots: 0,
        limit: 50 + 10 * (rows + width),
    };
    for r in 0..m_eq {
        let sign = if lp.equality_rhs[r] < 0.0 { -1.0 } else { 1.0 };
        for c in 0..n {
            t.data[r * width + c] = sign * lp.equalities[r * n + c];
        }
        t.data[r * width + artificial + r] = 1.0;
        t.data[r * width + width - 1] = sign * lp.equality_rhs[r];
        t.basis[r] = artificial + r;
    }
    for k in 0..m_le {
        let r = m_eq + k;
        t.data[r * width..r * width + n].copy_from_slice(&lp.upper_rows[k * n..(k + 1) * n]);
        t.data[r * width + n + k] = 1.0;
        t.data[r * width + width - 1] = lp.upper_rhs[k];
        t.basis[r] = n + k;
    }

    if m_eq > 0 {
        // Phase 1: maximise -sum(artificials); priced out, its row is -sum(equality rows).
        let obj = rows * width;
        for r in 0..m_eq {
            for c in (0..artificial).chain([width - 1]) {
                t.data[obj + c] -= t.data[r * width + c];
            }
        }
        if t.rhs(rows) < -FEASIBILITY_TOLERANCE {
            // Unbounded is impossible: the phase-1 objective is at most 0.
            t.optimise(artificial)?;
        }
        if t.rhs(rows) < -FEASIBILITY_TOLERANCE {
            return Ok(LpOutcome::Infeasible);
        }
        // Artificials still basic are at zero: pivot them out where their row allows.
        for r in 0..rows {
            if t.basis[r] >= artificial {
                let mut best = (None, 1e-9);
                for c in 0..artificial {
                    let a = t.at(r, c).abs();
                    if a > best.1 {
                        best = (Some(c), a);
                    }
                }
                if let Some(c) = best.0 {
                    t.pivot(r, c);
                }
            }
        }
    }

    // Phase 2: the objective row is c_B B^-1 A - c.
    let obj = rows * width;
    t.data[obj..obj + width].fill(0.0);
    for c in 0..n {
        t.data[obj + c] = -lp.objective[c];
    }
    for r in 0..rows {
        let b = t.basis[r];
        if b < n && lp.objective[b] != 0.0 {
            let cb = lp.objective[b];
            for c in 0..width {
                t.data[obj + c] += cb * t.data[r * width + c];
            }
        }
    }
    // Redundant rows whose artificial stayed basic are all zero outside it: they never limit a
    // ratio test, and artificials never enter.
    if !t.optimise(artificial)? {
        return Ok(LpOutcome::Unbounded);
    }
    let mut x = vec![0.0; n];
    for r in 0..rows {
        if t.basis[r] < n {
            x[t.basis[r]] = t.rhs(r).max(0.0);
        }
    }
    let value = lp.objective.iter().zip(&x).map(|(c, x)| c * x).sum();
    Ok(LpOutcome::Optimal { x, value })
}
