//! One sample of the load-side estimator: the prediction of both stages,
//! the sequential corrections by the encoder's joint model, the gyro and
//! the gravity angle (each gated as the module documentation says), and the
//! commit of a sample whose results are all finite. One function, inlined
//! into [`Estimator::step`]'s specialised copies: split into stages it
//! cost the steady-state step 6 % more instructions on the Cortex-M4F.

use super::*;

impl<T: Real> Estimator<T> {
    /// One sample (module docs).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn advance(
        &self,
        st: &mut EstimatorState<T>,
        input: &EstimatorInput<T>,
        jl_over_kj: T,
        deflection: T,
        steady: Option<&Steady<T>>,
        offsets: Option<&OffsetModel<T>>,
        dormant: bool,
    ) -> EstimatorOutput<T> {
        let mut skipped = [false; 4];
        let mut gated = [false; 4];
        let mut run = st.gated_run;
        let mut bias_test = st.bias_test;
        let mut start = false;
        let a = if input.angular_acceleration.finite() {
            input.angular_acceleration
        } else {
            skipped[2] = true;
            st.accel
        };
        let s = if input.friction_direction.finite() {
            input.friction_direction.within(-T::one(), T::one())
        } else {
            T::zero()
        };
        let mut x = st.x;
        let mut p = st.p;
        // the steady-state gains of this sample's friction direction
        let gains = steady.map(|g| if s == T::zero() { &g.rest } else { &g.moving });
        self.predict(
            &mut x,
            if gains.is_none() { Some(&mut p) } else { None },
            st.accel,
            a,
        );

        // the second stage's prediction: `U = F V - B e_0^T`, `B = [dt^2/2,
        // dt]` (`b_a` enters both ends of the linear acceleration)
        let mut off = st.offsets;
        if let Some(m) = offsets {
            let (dt, v) = (self.dt, &mut off.sensitivity);
            for j in 0..3 {
                let w = v[(1, j)];
                v[(0, j)] += dt * w;
            }
            v[(0, 0)] -= dt * dt * T::of(0.5);
            v[(1, 0)] -= dt;
            off.p += m.q;
        }

        // (`x - 0` is `x` to the bit, the plain step's deflection)
        let y_e = self.joint.load_angle_with(input.theta_m, a, jl_over_kj) - deflection;
        if !y_e.finite() {
            skipped[0] = true;
        } else if s != T::zero() {
            // h_enc . x, without the multiplications by the zeros of h_enc
            let nu = y_e - (x[0] + s * x[3]);
            // the joint correction carries `-(Jl/k_j) b_a` into y_e
            let sb = offsets.map(|_| {
                let v = &off.sensitivity;
                let mut r = v.row(0) + v.row(3) * s;
                r[0] -= jl_over_kj;
                r
            });
            let kv = Self::correct(
                gains,
                &mut x,
                &mut p,
                Row::Encoder(s),
                nu,
                self.r_enc,
                s,
                |g| (g.enc, g.var[0]),
            );
            Self::second_stage(&mut off, sb, nu, kv);
        }
        if input.gyro.finite() {
            let nu = input.gyro - (x[1] + x[2]);
            let sb = offsets.map(|_| off.sensitivity.row(1) + off.sensitivity.row(2));
            let (nu_b, extra) = Self::corrected(&off, sb, nu);
            if self.gate(gains, &p, &mut run[0], 0, nu_b, self.r_gyro, extra) {
                let kv = Self::correct(gains, &mut x, &mut p, Row::Gyro, nu, self.r_gyro, s, |g| {
                    (g.gyro, g.var[1])
                });
                Self::second_stage(&mut off, sb, nu, kv);
            } else {
                gated[1] = true;
            }
        } else {
            skipped[1] = true;
        }
        if let (Some(r), Some([gx, gy])) = (self.r_grav, input.gravity) {
            // the angle of the half-sum less the estimated offsets `h`
            let (gx, gy) = match offsets {
                None => (gx, gy),
                Some(_) => (gx - off.estimate[1], gy - off.estimate[2]),
            };
            if (gx + gy).finite() {
                let angle = gx.atan2_fast(gy);
                // with the offsets: the angle linear in `h` about `h^`, `y
                // + J h^ = th_l + J h`, `J = [0, y, -x] / |g|^2`
                let (y, sb) = match offsets {
                    None => (angle, None),
                    Some(_) => {
                        let inv = T::one() / (gx * gx + gy * gy);
                        let d = RowVector3::new(T::zero(), gy * inv, -gx * inv);
                        let y = angle + d[1] * off.estimate[1] + d[2] * off.estimate[2];
                        (y, Some(off.sensitivity.row(0) + d))
                    }
                };
                let nu = wrap(y - x[0]);
                let (nu_b, extra) = Self::corrected(&off, sb, nu);
                // the bias test, where the offsets' stage does not explain
                // a bias
                let mut biased = false;
                if offsets.is_none() {
                    (biased, start) = self.biased(gains, &p, &mut bias_test, nu, r, dormant);
                }
                if !biased && self.gate(gains, &p, &mut run[1], 1, nu_b, r, extra) {
                    let kv = Self::correct(gains, &mut x, &mut p, Row::Gravity, nu, r, s, |g| {
                        (g.grav, g.var[2])
                    });
                    Self::second_stage(&mut off, sb, nu, kv);
                } else {
                    gated[3] = true;
                }
            } else {
                skipped[3] = true;
            }
        }
        // steady-state covariances are finite by construction
        let finite = match gains {
            Some(_) => crate::all_finite(x.iter().copied()),
            None => crate::all_finite(x.iter().chain(p.iter()).copied()),
        } && (offsets.is_none()
            || crate::all_finite(
                off.sensitivity
                    .iter()
                    .chain(off.estimate.iter())
                    .chain(off.p.iter())
                    .copied(),
            ));
        if let Some(g) = gains {
            p = g.p;
        }
        // with the stage, what the two stages combine to must be finite too
        // (finite factors can overflow in their products)
        let finite = finite && (offsets.is_none() || Self::combines_finitely(&x, &p, &off));
        if finite {
            st.x = x;
            st.p = p;
            st.accel = a;
            st.gated_run = run;
            st.bias_test = bias_test;
            if start {
                // the dormant stage starts from its prior
                st.offsets = self.offsets_prior(true);
            }
            if offsets.is_some() {
                st.offsets = off;
            }
        } else {
            skipped = [true; 4];
        }
        let mut out = EstimatorOutput {
            theta_l: st.x[0],
            omega_l: st.x[1],
            gyro_bias: st.x[2],
            offset: st.x[3],
            accel_offset: [T::zero(); 3],
            var_theta_l: st.p[(0, 0)],
            var_omega_l: st.p[(1, 1)],
            var_offset: st.p[(3, 3)],
            skipped,
            gated,
        };
        if offsets.is_some() {
            Self::combine(&mut out, &st.offsets);
        }
        out
    }
}
