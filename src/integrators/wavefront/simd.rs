//! Four-wide vectors of 3D vectors (structure of arrays) over `wide`'s
//! `f32x4` (one SSE2 register on baseline x86-64), and the few geometric
//! helpers the shading needs,
//! each the lane-wise twin of a scalar function in `crate::geometry` or
//! `crate::sampling::warp`.

use std::f32::consts::{FRAC_1_PI, PI};
use std::ops::{Add, Div, Mul, Neg, Sub};

use glam::Vec3;
use wide::f32x4;

use crate::geometry::gamma;

/// Lanes of `f32`: four. (`f32x8` is two SSE2 registers on baseline
/// x86-64: the same operations per lane, but a vector of 3D vectors takes 6
/// of the 16 registers and the kernel spilled; measured, four lanes take
/// fewer instructions per lane.)
pub type F = f32x4;

/// Lanes per vector.
pub const W: usize = 4;

/// `W` 3D vectors, one per lane.
#[derive(Clone, Copy, Debug)]
pub struct V3 {
    /// The x components.
    pub x: F,
    /// The y components.
    pub y: F,
    /// The z components.
    pub z: F,
}

impl V3 {
    /// `v` in every lane.
    #[inline(always)]
    pub fn splat(v: Vec3) -> V3 {
        V3 {
            x: F::splat(v.x),
            y: F::splat(v.y),
            z: F::splat(v.z),
        }
    }

    /// The same lanes on every axis.
    #[inline(always)]
    pub fn splat_f(v: F) -> V3 {
        V3 { x: v, y: v, z: v }
    }

    /// Lane `i` from `f(i)`.
    #[inline(always)]
    pub fn gather(f: impl Fn(usize) -> Vec3) -> V3 {
        let (mut x, mut y, mut z) = ([0.0f32; W], [0.0f32; W], [0.0f32; W]);
        for i in 0..W {
            let v = f(i);
            x[i] = v.x;
            y[i] = v.y;
            z[i] = v.z;
        }
        V3 {
            x: F::from_array(x),
            y: F::from_array(y),
            z: F::from_array(z),
        }
    }

    /// Lane `i`.
    #[inline(always)]
    pub fn lane(&self, i: usize) -> Vec3 {
        Vec3::new(
            self.x.as_array()[i],
            self.y.as_array()[i],
            self.z.as_array()[i],
        )
    }

    /// Lane-wise dot product.
    #[inline(always)]
    pub fn dot(self, o: V3) -> F {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    /// Lane-wise cross product.
    #[inline(always)]
    pub fn cross(self, o: V3) -> V3 {
        V3 {
            x: self.y * o.z - o.y * self.z,
            y: self.z * o.x - o.z * self.x,
            z: self.x * o.y - o.x * self.y,
        }
    }

    /// Lane-wise absolute value of each component.
    #[inline(always)]
    pub fn abs(self) -> V3 {
        V3 {
            x: self.x.abs(),
            y: self.y.abs(),
            z: self.z.abs(),
        }
    }

    /// Lane-wise largest component.
    #[inline(always)]
    pub fn max_element(self) -> F {
        self.x.max(self.y).max(self.z)
    }

    /// Lane-wise squared length.
    #[inline(always)]
    pub fn length_squared(self) -> F {
        self.dot(self)
    }

    /// `glam`'s `normalize_or_zero`: zero where the length is zero or the
    /// reciprocal is not finite.
    #[inline(always)]
    pub fn normalize_or_zero(self) -> V3 {
        let rcp = F::ONE / self.length_squared().sqrt();
        let ok = rcp.is_finite() & rcp.simd_gt(F::ZERO);
        let r = ok.select(rcp, F::ZERO);
        self * r
    }

    /// Lane-wise `if m { a } else { b }`.
    #[inline(always)]
    pub fn select(m: F, a: V3, b: V3) -> V3 {
        V3 {
            x: m.select(a.x, b.x),
            y: m.select(a.y, b.y),
            z: m.select(a.z, b.z),
        }
    }

    /// Lane-wise product with a vector.
    #[inline(always)]
    pub fn mul_v(self, o: V3) -> V3 {
        V3 {
            x: self.x * o.x,
            y: self.y * o.y,
            z: self.z * o.z,
        }
    }

    /// Every component finite.
    #[inline(always)]
    pub fn is_finite(self) -> F {
        self.x.is_finite() & self.y.is_finite() & self.z.is_finite()
    }
}

impl Add for V3 {
    type Output = V3;
    #[inline(always)]
    fn add(self, o: V3) -> V3 {
        V3 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
}

impl Sub for V3 {
    type Output = V3;
    #[inline(always)]
    fn sub(self, o: V3) -> V3 {
        V3 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
}

impl Neg for V3 {
    type Output = V3;
    #[inline(always)]
    fn neg(self) -> V3 {
        V3 {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
}

impl Mul<F> for V3 {
    type Output = V3;
    #[inline(always)]
    fn mul(self, s: F) -> V3 {
        V3 {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }
}

impl Div<F> for V3 {
    type Output = V3;
    #[inline(always)]
    fn div(self, s: F) -> V3 {
        V3 {
            x: self.x / s,
            y: self.y / s,
            z: self.z / s,
        }
    }
}

/// `Frame::from_normal` (Duff et al. 2017): tangents `s`, `t` of unit `n`.
#[inline(always)]
pub fn frame(n: V3) -> (V3, V3) {
    let sign = F::ONE.copysign(n.z);
    let a = -F::ONE / (sign + n.z);
    let b = n.x * n.y * a;
    let s = V3 {
        x: F::ONE + sign * n.x * n.x * a,
        y: sign * b,
        z: -sign * n.x,
    };
    let t = V3 {
        x: b,
        y: sign + n.y * n.y * a,
        z: -n.y,
    };
    (s, t)
}

/// `geometry::offset_ray_origin`, lane-wise.
#[inline(always)]
pub fn offset_ray_origin(p: V3, p_error: V3, n: V3, w: V3) -> V3 {
    let pmax = p.abs().max_element();
    let d = n.abs().dot(p_error).max(F::splat(gamma(2)) * pmax);
    let d = d + F::splat(gamma(1)) * (pmax + d);
    let d = w.dot(n).simd_lt(F::ZERO).select(-d, d);
    p + n * d
}

/// `warp::square_to_cosine_hemisphere` (Malley: the concentric disk lifted
/// to the hemisphere), lane-wise; the sine and cosine are `wide`'s
/// polynomials, not libm's, so the last bits may differ.
#[inline(always)]
pub fn square_to_cosine_hemisphere(ux: F, uy: F) -> V3 {
    let ox = F::splat(2.0) * ux - F::ONE;
    let oy = F::splat(2.0) * uy - F::ONE;
    let zero = ox.simd_eq(F::ZERO) & oy.simd_eq(F::ZERO);
    let first = ox.abs().simd_gt(oy.abs());
    let q = F::splat(PI / 4.0);
    let r = first.select(ox, oy);
    let theta = first.select(q * (oy / ox), F::splat(PI / 2.0) - q * (ox / oy));
    let (s, c) = theta.sin_cos();
    let dx = zero.select(F::ZERO, r * c);
    let dy = zero.select(F::ZERO, r * s);
    let z = (F::ONE - dx * dx - dy * dy).max(F::ZERO).sqrt();
    V3 { x: dx, y: dy, z }
}

/// `warp::cosine_hemisphere_pdf`.
#[inline(always)]
pub fn cosine_hemisphere_pdf(cos_theta: F) -> F {
    cos_theta.max(F::ZERO) * F::splat(FRAC_1_PI)
}

/// `path::power_heuristic`, lane-wise: 1 where `a^2` is not finite, 0 where
/// both densities are 0.
#[inline(always)]
pub fn power_heuristic(a: F, b: F) -> F {
    let (a2, b2) = (a * a, b * b);
    let sum = a2 + b2;
    let w = sum.simd_gt(F::ZERO).select(a2 / sum, F::ZERO);
    a2.is_finite().select(w, F::ONE)
}

/// The lanes of a mask as bits (lane `i` is bit `i`).
#[inline(always)]
pub fn bits(m: F) -> u32 {
    m.to_bitmask()
}
