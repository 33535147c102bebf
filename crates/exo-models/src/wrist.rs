//! The wrist's supination-pronation (SP) constraint (tawe-model.md §8.3, holonomic form).
//!
//! The wrist rotation is `R = Rz(RUD) Ry(SP) Rx(FE)` (radial-ulnar deviation, then
//! supination-pronation, then flexion-extension), quaternion
//! `mu = qz(RUD) (x) qy(SP) (x) qx(FE)`. With `h` the principal square root of `mu` (the "half
//! rotation" of the radiocarpal and midcarpal joints), the constraint is
//! `r7 = mu_y - 1/2 sin(roll(h)) sin(yaw(h)) = 0`: SP is not free but follows RUD and FE
//! (to second order `SP ~ -RUD FE / 4`).
//!
//! Its gradient and `qd^T (d2 r7/dq2) qd` come from nested forward-mode dual numbers over the
//! caller's scalar, so they stay exact when the caller itself differentiates.

use multibody::num_dual::{Derivative, Dual2, DualNum, DualVec};
use multibody::Scalar;
use nalgebra::{Const, U1};

/// The wrist quaternion `mu = qz(RUD) (x) qy(SP) (x) qx(FE)` (scalar first), multiplied out:
/// with `c_k = cos(angle_k / 2)`, `s_k = sin(angle_k / 2)`,
/// `qz (x) qy = (cz cy, -sz sy, cz sy, sz cy)`, then the product with `(cx, sx, 0, 0)`.
fn wrist_quaternion<S: DualNum<Primitive = f64> + Copy>(rud: S, fe: S, sp: S) -> [S; 4] {
    let (sz, cz) = (rud * 0.5).sin_cos();
    let (sy, cy) = (sp * 0.5).sin_cos();
    let (sx, cx) = (fe * 0.5).sin_cos();
    let (aw, ax, ay, az) = (cz * cy, -(sz * sy), cz * sy, sz * cy);
    [
        aw * cx - ax * sx,
        aw * sx + ax * cx,
        ay * cx + az * sx,
        az * cx - ay * sx,
    ]
}

/// The residual `r7(RUD, FE, SP)` (dimensionless) for any scalar.
pub fn residual<S: DualNum<Primitive = f64> + Copy>(rud: S, fe: S, sp: S) -> S {
    let mu = wrist_quaternion(rud, fe, sp);
    let hw = ((mu[0] + 1.0) * 0.5).sqrt();
    let k = (hw * 2.0).recip();
    let (hx, hy, hz) = (mu[1] * k, mu[2] * k, mu[3] * k);
    let roll = ((hy * hz + hw * hx) * 2.0).atan2(hw * hw - hx * hx - hy * hy + hz * hz);
    let yaw = ((hx * hy + hw * hz) * 2.0).atan2(hw * hw + hx * hx - hy * hy - hz * hz);
    mu[2] - roll.sin() * yaw.sin() * 0.5
}

/// Residual and gradient `d r7/d(RUD, FE, SP)` at `q = [RUD, FE, SP]` \[rad\].
pub fn gradient<T: Scalar>(q: [T; 3]) -> (T, [T; 3]) {
    let seed = |i: usize| DualVec::new(q[i], Derivative::derivative_generic(Const::<3>, U1, i));
    let r = residual(seed(0), seed(1), seed(2));
    let g = r.eps.unwrap_generic(Const::<3>, U1);
    (r.re, [g[0], g[1], g[2]])
}

/// `qd^T (d2 r7/dq2) qd`, the constraint's `dJ/dt qd` [rad/s^2]: the second derivative of r7
/// along the line `q + t qd`.
pub fn velocity_product<T: Scalar>(q: [T; 3], qd: [T; 3]) -> T {
    let line = |i: usize| Dual2::new(q[i], qd[i], T::zero());
    residual(line(0), line(1), line(2)).v2
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn hamilton(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
        [
            a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
        ]
    }

    #[test]
    fn multiplied_out_quaternion_equals_the_hamilton_products() {
        let (rud, fe, sp) = (0.4f64, -1.1f64, 0.25f64);
        let q = |k: usize, a: f64| {
            let mut v = [(a / 2.0).cos(), 0.0, 0.0, 0.0];
            v[k] = (a / 2.0).sin();
            v
        };
        let expected = hamilton(hamilton(q(3, rud), q(2, sp)), q(1, fe));
        let got = wrist_quaternion(rud, fe, sp);
        for k in 0..4 {
            assert_relative_eq!(got[k], expected[k], epsilon = 1e-15);
        }
    }

    #[test]
    fn at_the_origin_the_jacobian_is_half_on_sp() {
        let (r, g) = gradient([0.0, 0.0, 0.0]);
        assert_eq!(r, 0.0);
        assert_relative_eq!(g[0], 0.0, epsilon = 1e-15);
        assert_relative_eq!(g[1], 0.0, epsilon = 1e-15);
        assert_relative_eq!(g[2], 0.5, epsilon = 1e-15);
    }

    #[test]
    fn gradient_and_curvature_match_central_differences() {
        let q = [-0.4, 0.9, -0.1];
        let qd = [1.3, -0.7, 0.2];
        let (_, g) = gradient(q);
        let jdot = velocity_product(q, qd);
        let h = 1e-5;
        for i in 0..3 {
            let mut p = q;
            let mut m = q;
            p[i] += h;
            m[i] -= h;
            let fd = (residual(p[0], p[1], p[2]) - residual(m[0], m[1], m[2])) / (2.0 * h);
            assert_relative_eq!(g[i], fd, epsilon = 1e-9);
        }
        let along = |t: f64| residual(q[0] + t * qd[0], q[1] + t * qd[1], q[2] + t * qd[2]);
        let fd2 = (along(h) - 2.0 * along(0.0) + along(-h)) / (h * h);
        assert_relative_eq!(jdot, fd2, epsilon = 1e-4);
    }

    #[test]
    fn squared_z_then_x_rotations_satisfy_the_constraint() {
        // (Rz(a) Rx(b))^2 gives r7 = 0 exactly (tawe-model.md §8.3). Its RUD/SP/FE angles are
        // recovered from the rotation matrix of R = Rz(RUD) Ry(SP) Rx(FE).
        let (a, b) = (0.3f64, -0.5f64);
        let half = multibody::elementary(multibody::Axis::Z, a)
            * multibody::elementary(multibody::Axis::X, b);
        let r = half * half;
        let sp = (-r[(2, 0)]).asin();
        let rud = r[(1, 0)].atan2(r[(0, 0)]);
        let fe = r[(2, 1)].atan2(r[(2, 2)]);
        assert_relative_eq!(residual(rud, fe, sp), 0.0, epsilon = 1e-15);
    }
}
