//! The accelerometer offsets' second stage (the module documentation,
//! "Accelerometer offsets: a second stage"): its prior, its update beside
//! each first-stage correction, and the two stages combined.

use super::*;

impl<T: Real> Estimator<T> {
    /// The offsets' stage at its prior (zero estimate and sensitivity), to
    /// run from now on if `active`.
    pub(super) fn offsets_prior(&self, active: bool) -> OffsetState<T> {
        OffsetState {
            estimate: Vector3::zeros(),
            p: self.offsets.map_or(Matrix3::zeros(), |o| o.p0),
            sensitivity: Matrix4x3::zeros(),
            active,
        }
    }

    /// Whether the first stage's `x`, `p` combined with the second's `o`
    /// give finite estimates and variances.
    #[inline(never)]
    pub(super) fn combines_finitely(x: &Vector4<T>, p: &Matrix4<T>, o: &OffsetState<T>) -> bool {
        let mut out = EstimatorOutput {
            theta_l: x[0],
            omega_l: x[1],
            gyro_bias: x[2],
            offset: x[3],
            var_theta_l: p[(0, 0)],
            var_omega_l: p[(1, 1)],
            var_offset: p[(3, 3)],
            ..EstimatorOutput::default()
        };
        Self::combine(&mut out, o);
        crate::all_finite([
            out.theta_l,
            out.omega_l,
            out.gyro_bias,
            out.offset,
            out.var_theta_l,
            out.var_omega_l,
            out.var_offset,
        ])
    }

    /// The two stages combined: `x = x~ + V o`, `P = P~ + V P_o V^T`, into
    /// the first stage's output `out`.
    #[inline(never)]
    pub(super) fn combine(out: &mut EstimatorOutput<T>, o: &OffsetState<T>) {
        let dx = o.sensitivity * o.estimate;
        let vp = o.sensitivity * o.p;
        let var = |i: usize| vp.row(i).dot(&o.sensitivity.row(i));
        out.theta_l += dx[0];
        out.omega_l += dx[1];
        out.gyro_bias += dx[2];
        out.offset += dx[3];
        out.accel_offset = [o.estimate[0], o.estimate[1], o.estimate[2]];
        out.var_theta_l += var(0);
        out.var_omega_l += var(1);
        out.var_offset += var(3);
    }

    /// A first-stage innovation `nu` corrected by the second stage (`nu -
    /// S_o o^`, with `S_o = h V + d` its sensitivity to the offsets), and
    /// the variance the offsets add to it, `S_o P_o S_o^T`; `nu` itself
    /// without them.
    #[inline(always)]
    pub(super) fn corrected(
        off: &OffsetState<T>,
        sb: Option<RowVector3<T>>,
        nu: T,
    ) -> (T, Option<T>) {
        match sb {
            Some(sb) => (
                nu - sb.dot(&off.estimate.transpose()),
                Some((sb * off.p).dot(&sb)),
            ),
            None => (nu, None),
        }
    }

    /// The second stage's update by a measurement that the first stage took
    /// with gain `k` and innovation variance `s` (`kv`), innovation `nu` and
    /// sensitivity `sb` to the offsets (`None`: no stage).
    #[inline(always)]
    pub(super) fn second_stage(
        off: &mut OffsetState<T>,
        sb: Option<RowVector3<T>>,
        nu: T,
        kv: (Vector4<T>, T),
    ) {
        if let Some(sb) = sb {
            Self::offsets_update(off, sb, nu, kv);
        }
    }

    /// The Kalman update of `o` on the corrected innovation, with variance
    /// `s + S_o P_o S_o^T`, and `V <- V - k S_o` (the first stage's update
    /// applied to its sensitivity). Out of line: the stage's arithmetic is
    /// not worth its code in each of the step's specialised copies.
    #[inline(never)]
    fn offsets_update(off: &mut OffsetState<T>, sb: RowVector3<T>, nu: T, kv: (Vector4<T>, T)) {
        let (k, s) = kv;
        let ps = off.p * sb.transpose();
        let var = sb.dot(&ps.transpose()) + s;
        let gain = ps / var;
        off.estimate += gain * (nu - sb.dot(&off.estimate.transpose()));
        off.p -= gain * ps.transpose();
        off.p = (off.p + off.p.transpose()) * T::of(0.5);
        off.sensitivity -= k * sb;
    }
}
