//! The fast form of the plain Kalman step (every gyro present, nothing adapting): the same
//! filter as the general step, organised for speed (see [`Core::plain`]).

use super::core::Core;
use nalgebra::SVector;

impl<const N: usize, const S: usize> Core<N, S> {
    /// The plain filter's step with every gyro present: the same filter as the general step
    /// below, organised for speed. P is held split as its bias block (N columns of N), the
    /// bias-rate column and the rate's variance, so that every operation is on whole columns
    /// of N lanes; S = L D L' is factored square-root free (LDL', Cholesky without the square
    /// roots: one division per pivot on the step's critical path instead of a square root and
    /// a division); and the Joseph form is taken as P - (K V' + V K') with V = U - K S / 2,
    /// U = P- H' (the Joseph expression multiplied out: (I - K H) P- (I - K H)' + K R K'
    /// = P- - K U' - U K' + K S K'), which is symmetric to the bit by construction.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // lane loops over fixed N, written alike
    pub(crate) fn plain(&mut self, z: &SVector<f64, N>) -> f64 {
        // Predict (A = I): P- = P + Q, split.
        let mut c = [[0.0; N]; N];
        let mut v = [0.0; N];
        for j in 0..N {
            for i in 0..N {
                c[j][i] = self.p[(i, j)] + self.q[(i, j)];
            }
            v[j] = self.p[(j, N)] + self.q[(j, N)];
        }
        let pww = self.p[(N, N)] + self.q[(N, N)];
        let xw = self.x[N];
        // U = P- H' (bias rows ub, column j = [C + v 1']_j; rate row t = v + pww) and the
        // lower triangle of S = H U + R (column j, lanes i >= j).
        let mut ub = [[0.0; N]; N];
        let mut t = [0.0; N];
        let mut s = [[0.0; N]; N];
        for j in 0..N {
            t[j] = v[j] + pww;
            for i in 0..N {
                ub[j][i] = c[j][i] + v[i];
                s[j][i] = ub[j][i] + t[j] + self.r[(i, j)];
            }
        }
        let mut e = [0.0; N];
        for i in 0..N {
            e[i] = z[i] - self.x[i] - xw;
        }
        let info = &mut self.info;
        info.start(0);
        // S = L D L': w[j] = column j of L D, l[j] = column j of L, inv[j] = 1 / D_jj (lanes
        // above the diagonal are not used).
        let mut w = [[0.0; N]; N];
        let mut l = [[0.0; N]; N];
        let mut inv = [0.0; N];
        for j in 0..N {
            let mut wj = s[j];
            for k in 0..j {
                let ljk = l[k][j];
                for i in 0..N {
                    wj[i] -= w[k][i] * ljk;
                }
            }
            let d = wj[j];
            if !(d > 0.0 && d.is_finite()) {
                info.update_skipped = true;
                self.store_p(&c, &v, pww);
                return xw;
            }
            inv[j] = 1.0 / d;
            for i in 0..N {
                l[j][i] = wj[i] * inv[j];
            }
            w[j] = wj;
        }
        // K = U S^-1: B L' = U forward, A = B D^-1, K L = A backward; the rate row alongside.
        let mut kb = ub;
        let mut kw = t;
        for j in 0..N {
            for k in 0..j {
                let ljk = l[k][j];
                for i in 0..N {
                    kb[j][i] -= kb[k][i] * ljk;
                }
                kw[j] -= kw[k] * ljk;
            }
        }
        for j in 0..N {
            for i in 0..N {
                kb[j][i] *= inv[j];
            }
            kw[j] *= inv[j];
        }
        for j in (0..N).rev() {
            for k in (j + 1..N).rev() {
                let lkj = l[j][k];
                for i in 0..N {
                    kb[j][i] -= kb[k][i] * lkj;
                }
                kw[j] -= kw[k] * lkj;
            }
        }
        // NIS = e' S^-1 e = sum f_j^2 / D_jj with L f = e.
        let mut f = e;
        let mut nis = 0.0;
        for j in 0..N {
            for k in 0..j {
                f[j] -= l[k][j] * f[k];
            }
            nis += f[j] * f[j] * inv[j];
        }
        // X+ = X- + K e.
        let mut dxb = [0.0; N];
        let mut dxw = 0.0;
        for j in 0..N {
            for i in 0..N {
                dxb[i] += kb[j][i] * e[j];
            }
            dxw += kw[j] * e[j];
        }
        // V = U - K S / 2 (S symmetric: its lower triangle read both ways).
        let sym = |a: usize, b: usize| if a >= b { s[b][a] } else { s[a][b] };
        let mut vb = ub;
        let mut vw = t;
        for j in 0..N {
            let mut col = [0.0; N];
            let mut rw = 0.0;
            for m in 0..N {
                let smj = sym(m, j);
                for i in 0..N {
                    col[i] += kb[m][i] * smj;
                }
                rw += kw[m] * smj;
            }
            for i in 0..N {
                vb[j][i] -= 0.5 * col[i];
            }
            vw[j] -= 0.5 * rw;
        }
        // P+ = P- - (K V' + V K'): entry (i, j) of K V' and entry (j, i) of V K' are the same
        // products summed in the same order, so P+ comes out exactly symmetric.
        let mut cn = c;
        for j in 0..N {
            let mut kv = [0.0; N];
            let mut vk = [0.0; N];
            for m in 0..N {
                let (vjm, kjm) = (vb[m][j], kb[m][j]);
                for i in 0..N {
                    kv[i] += kb[m][i] * vjm;
                    vk[i] += vb[m][i] * kjm;
                }
            }
            for i in 0..N {
                cn[j][i] -= kv[i] + vk[i];
            }
        }
        let mut kv = [0.0; N];
        let mut vk = [0.0; N];
        let mut kvw = 0.0;
        for m in 0..N {
            for i in 0..N {
                kv[i] += kb[m][i] * vw[m];
                vk[i] += vb[m][i] * kw[m];
            }
            kvw += kw[m] * vw[m];
        }
        let mut vn = v;
        for i in 0..N {
            vn[i] -= kv[i] + vk[i];
        }
        let pwwn = pww - (kvw + kvw);
        // A NaN or an infinity anywhere makes the sum non-finite.
        let mut total = pwwn + dxw;
        for j in 0..N {
            for i in 0..N {
                total += cn[j][i];
            }
            total += vn[j] + dxb[j];
        }
        info.innovation.copy_from_slice(&e);
        info.nis = nis;
        if !total.is_finite() {
            info.rolled_back = true;
            self.store_p(&c, &v, pww);
            return xw;
        }
        for i in 0..N {
            self.x[i] += dxb[i];
        }
        self.x[N] += dxw;
        self.store_p(&cn, &vn, pwwn);
        self.info.p_repaired = self.repair_p();
        self.x[N]
    }

    /// P from its split form.
    #[inline(always)]
    fn store_p(&mut self, c: &[[f64; N]; N], v: &[f64; N], pww: f64) {
        for j in 0..N {
            for (i, cji) in c[j].iter().enumerate() {
                self.p[(i, j)] = *cji;
            }
            self.p[(j, N)] = v[j];
            self.p[(N, j)] = v[j];
        }
        self.p[(N, N)] = pww;
    }
}

#[cfg(test)]
mod tests {
    use super::super::model::tests::model;
    use super::*;

    /// The fast step (every gyro present, not adapting) is the general step's filter: the
    /// same output to round-off, over long runs and for every size.
    #[test]
    fn the_fast_step_is_the_general_one() {
        fn check<const N: usize, const S: usize>(seed: u64) {
            let m = model(N);
            let (mut fast, mut general) = (Core::<N, S>::new(&m, None), Core::<N, S>::new(&m, None));
            let mut s = crate::rng::Stream::new(seed, N as u32, 0);
            let present = [true; N];
            let mut worst = 0.0f64;
            for k in 0..20_000 {
                let w = 3.0 * (k as f64 * 0.01).sin();
                let z = SVector::<f64, N>::from_fn(|_, _| w + 0.05 * s.normal());
                let (a, b) = (fast.plain(&z), general.general(&z, &present, 0));
                worst = worst.max((a - b).abs());
                assert_eq!(fast.p, fast.p.transpose(), "N = {N}: P not symmetric at step {k}");
            }
            assert!(worst < 1e-12, "N = {N}: worst difference {worst:e} deg/s");
            let scale = general.p.abs().max();
            assert!((fast.p - general.p).abs().max() < 1e-9 * scale, "N = {N}: P differs");
            assert!((fast.info.nis - general.info.nis).abs() < 1e-9 * general.info.nis.max(1.0));
            assert_eq!(fast.info.innovation.len(), N);
        }
        check::<1, 2>(1);
        check::<2, 3>(2);
        check::<3, 4>(3);
        check::<4, 5>(4);
        check::<8, 9>(5);
        check::<16, 17>(6);
    }
}
