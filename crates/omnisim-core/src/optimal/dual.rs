//! Second-order forward-mode derivatives in two variables, for the Newton steps of
//! `segment`: every term of the objective depends on the squared speeds at the two ends of
//! one interval, (b_j, b_{j+1}), so a value with its gradient and Hessian in those two is
//! all the tridiagonal Newton system needs. One generic cost function serves both the
//! line search (`f64`) and the Newton step (`D2`), so they cannot disagree.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// What the cost functions compute with: `f64` or [`D2`].
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    fn cst(x: f64) -> Self;
    fn val(self) -> f64;
    fn sqrt(self) -> Self;
    fn ln(self) -> Self;
    /// `0.5 (x + sqrt(x² + ε²))`: max(x, 0) smoothed over a width ε.
    fn soft_max0(self, eps: f64) -> Self {
        ((self * self + eps * eps).sqrt() + self) * 0.5
    }
    /// `x / sqrt(x² + ε²)`: sgn(x) smoothed over a width ε.
    fn soft_sign(self, eps: f64) -> Self {
        self / (self * self + eps * eps).sqrt()
    }
}

impl Real for f64 {
    #[inline]
    fn cst(x: f64) -> f64 {
        x
    }
    #[inline]
    fn val(self) -> f64 {
        self
    }
    #[inline]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline]
    fn ln(self) -> f64 {
        f64::ln(self)
    }
}

/// A value with its gradient `g` and Hessian `h = [h00, h01, h11]` in two variables.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct D2 {
    pub v: f64,
    pub g: [f64; 2],
    pub h: [f64; 3],
}

impl D2 {
    /// Variable `i` (0 or 1) at value `v`.
    pub fn var(v: f64, i: usize) -> D2 {
        let mut g = [0.0; 2];
        g[i] = 1.0;
        D2 { v, g, h: [0.0; 3] }
    }

    /// `f(self)` from f, f', f'' at the value.
    #[inline]
    fn chain(self, f: f64, d1: f64, d2: f64) -> D2 {
        let [g0, g1] = self.g;
        let [h00, h01, h11] = self.h;
        D2 {
            v: f,
            g: [d1 * g0, d1 * g1],
            h: [
                d1 * h00 + d2 * g0 * g0,
                d1 * h01 + d2 * g0 * g1,
                d1 * h11 + d2 * g1 * g1,
            ],
        }
    }
}

impl Real for D2 {
    #[inline]
    fn cst(x: f64) -> D2 {
        D2 {
            v: x,
            ..D2::default()
        }
    }
    #[inline]
    fn val(self) -> f64 {
        self.v
    }
    #[inline]
    fn sqrt(self) -> D2 {
        let s = self.v.sqrt();
        self.chain(s, 0.5 / s, -0.25 / (s * self.v))
    }
    #[inline]
    fn ln(self) -> D2 {
        let r = 1.0 / self.v;
        self.chain(self.v.ln(), r, -r * r)
    }
}

impl Add for D2 {
    type Output = D2;
    #[inline]
    fn add(self, o: D2) -> D2 {
        D2 {
            v: self.v + o.v,
            g: [self.g[0] + o.g[0], self.g[1] + o.g[1]],
            h: [self.h[0] + o.h[0], self.h[1] + o.h[1], self.h[2] + o.h[2]],
        }
    }
}

impl Sub for D2 {
    type Output = D2;
    #[inline]
    fn sub(self, o: D2) -> D2 {
        D2 {
            v: self.v - o.v,
            g: [self.g[0] - o.g[0], self.g[1] - o.g[1]],
            h: [self.h[0] - o.h[0], self.h[1] - o.h[1], self.h[2] - o.h[2]],
        }
    }
}

impl Mul for D2 {
    type Output = D2;
    #[inline]
    fn mul(self, o: D2) -> D2 {
        let (a, b) = (self, o);
        D2 {
            v: a.v * b.v,
            g: [a.g[0] * b.v + a.v * b.g[0], a.g[1] * b.v + a.v * b.g[1]],
            h: [
                a.h[0] * b.v + 2.0 * a.g[0] * b.g[0] + a.v * b.h[0],
                a.h[1] * b.v + a.g[0] * b.g[1] + a.g[1] * b.g[0] + a.v * b.h[1],
                a.h[2] * b.v + 2.0 * a.g[1] * b.g[1] + a.v * b.h[2],
            ],
        }
    }
}

impl Div for D2 {
    type Output = D2;
    #[inline]
    fn div(self, o: D2) -> D2 {
        let r = 1.0 / o.v;
        self * o.chain(r, -r * r, 2.0 * r * r * r)
    }
}

impl Neg for D2 {
    type Output = D2;
    #[inline]
    fn neg(self) -> D2 {
        D2 {
            v: -self.v,
            g: [-self.g[0], -self.g[1]],
            h: [-self.h[0], -self.h[1], -self.h[2]],
        }
    }
}

impl Add<f64> for D2 {
    type Output = D2;
    #[inline]
    fn add(mut self, o: f64) -> D2 {
        self.v += o;
        self
    }
}

impl Sub<f64> for D2 {
    type Output = D2;
    #[inline]
    fn sub(mut self, o: f64) -> D2 {
        self.v -= o;
        self
    }
}

impl Mul<f64> for D2 {
    type Output = D2;
    #[inline]
    fn mul(self, o: f64) -> D2 {
        D2 {
            v: self.v * o,
            g: [self.g[0] * o, self.g[1] * o],
            h: [self.h[0] * o, self.h[1] * o, self.h[2] * o],
        }
    }
}

impl Div<f64> for D2 {
    type Output = D2;
    #[inline]
    fn div(self, o: f64) -> D2 {
        self * (1.0 / o)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The derivatives of f(x, y) = ln(x) sqrt(x y) / (x + y) against finite differences.
    #[test]
    fn derivatives_match_finite_differences() {
        fn f<T: Real>(x: T, y: T) -> T {
            x.ln() * (x * y).sqrt() / (x + y) + (x - 0.3).soft_max0(0.1)
        }
        let (x, y) = (1.3, 0.7);
        let d = f(D2::var(x, 0), D2::var(y, 1));
        let h = 1e-4;
        let fx = |x: f64, y: f64| f(x, y);
        let gx = (fx(x + h, y) - fx(x - h, y)) / (2.0 * h);
        let gy = (fx(x, y + h) - fx(x, y - h)) / (2.0 * h);
        let hxx = (fx(x + h, y) - 2.0 * fx(x, y) + fx(x - h, y)) / (h * h);
        let hyy = (fx(x, y + h) - 2.0 * fx(x, y) + fx(x, y - h)) / (h * h);
        let hxy = (fx(x + h, y + h) - fx(x + h, y - h) - fx(x - h, y + h) + fx(x - h, y - h))
            / (4.0 * h * h);
        assert!((d.v - fx(x, y)).abs() < 1e-12);
        for (a, b) in [
            (d.g[0], gx),
            (d.g[1], gy),
            (d.h[0], hxx),
            (d.h[1], hxy),
            (d.h[2], hyy),
        ] {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
    }
}
