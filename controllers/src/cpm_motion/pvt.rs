//! PVT contours (cubic Hermite in time) and the reference move's jog.

// ---------------------------------------------------------------------------------------------
// Trajectories
// ---------------------------------------------------------------------------------------------

/// A PVT contour: (time, position, velocity) points, cubic Hermite in time between them.
#[derive(Clone, Debug, PartialEq)]
pub struct Pvt {
    /// Point spacing, s.
    dt: f64,
    /// (counts, counts/s) at t = k·dt.
    points: Vec<(f64, f64)>,
    /// Knee angle of each point, deg (what the contour commands).
    knee: Vec<f64>,
}

impl Pvt {
    /// The contour of a knee move from `from_deg` to `to_deg` at `speed_deg_s` with ramps of
    /// `accel_deg_s2`, points every `dt` s; `counts_of` maps a knee angle to encoder counts and
    /// `dcounts_ddeg` gives its derivative.
    pub fn knee_move(
        from_deg: f64,
        to_deg: f64,
        speed_deg_s: f64,
        accel_deg_s2: f64,
        dt: f64,
        counts_of: impl Fn(f64) -> (f64, f64),
    ) -> Self {
        let dist = (to_deg - from_deg).abs();
        let dir = if to_deg >= from_deg { 1.0 } else { -1.0 };
        // Trapezoid (or triangle when the move is short).
        let (v, t_acc) = if speed_deg_s * speed_deg_s / accel_deg_s2 <= dist {
            (speed_deg_s, speed_deg_s / accel_deg_s2)
        } else {
            let v = (dist * accel_deg_s2).sqrt();
            (v, v / accel_deg_s2)
        };
        let d_acc = 0.5 * v * t_acc;
        let t_cruise = if v > 0.0 {
            (dist - 2.0 * d_acc) / v
        } else {
            0.0
        };
        let total = 2.0 * t_acc + t_cruise;
        let profile = |t: f64| -> (f64, f64) {
            let t = t.clamp(0.0, total);
            let (x, w) = if t < t_acc {
                (0.5 * accel_deg_s2 * t * t, accel_deg_s2 * t)
            } else if t < t_acc + t_cruise {
                (d_acc + v * (t - t_acc), v)
            } else {
                let td = total - t;
                (dist - 0.5 * accel_deg_s2 * td * td, accel_deg_s2 * td)
            };
            (from_deg + dir * x, dir * w)
        };
        let n = (total / dt).ceil() as usize + 1;
        let mut points = Vec::with_capacity(n);
        let mut knee = Vec::with_capacity(n);
        for k in 0..n {
            let (deg, w) = profile(k as f64 * dt);
            let (c, dc) = counts_of(deg);
            points.push((c, dc * w));
            knee.push(deg);
        }
        Pvt { dt, points, knee }
    }

    /// A straight-line move of `from` to `to` counts at `speed` counts/s with ramps of `accel`
    /// counts/s², points every `dt` s (a Motion Assistant straight-line move; [`Pvt::at`] then
    /// gives counts twice).
    pub fn line(from: f64, to: f64, speed: f64, accel: f64, dt: f64) -> Self {
        Pvt::knee_move(from, to, speed, accel, dt, |c| (c, 1.0))
    }

    /// Duration, s.
    pub fn duration(&self) -> f64 {
        self.dt * (self.points.len().saturating_sub(1)) as f64
    }

    /// Commanded (counts, knee deg) at `t` s into the move (holding the end after it).
    #[inline]
    pub fn at(&self, t: f64) -> (f64, f64) {
        let last = self.points.len() - 1;
        if t >= self.duration() {
            return (self.points[last].0, self.knee[last]);
        }
        let t = t.max(0.0);
        let k = ((t / self.dt) as usize).min(last - 1);
        let u = (t - k as f64 * self.dt) / self.dt;
        let (p0, v0) = self.points[k];
        let (p1, v1) = self.points[k + 1];
        let h = self.dt;
        let (u2, u3) = (u * u, u * u * u);
        let pos = (2.0 * u3 - 3.0 * u2 + 1.0) * p0
            + (u3 - 2.0 * u2 + u) * h * v0
            + (-2.0 * u3 + 3.0 * u2) * p1
            + (u3 - u2) * h * v1;
        let knee = self.knee[k] + u * (self.knee[k + 1] - self.knee[k]);
        (pos, knee)
    }

    /// Direction of the move: +1 forward (counts rising), −1 reverse.
    pub fn direction(&self) -> f64 {
        let last = self.points.len() - 1;
        (self.points[last].0 - self.points[0].0).signum()
    }
}

/// A velocity move of the trajectory generator (the reference move): ramps to `v` and holds it
/// until told to stop, then ramps down.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Jog {
    pub(super) pos: f64,
    pub(super) vel: f64,
    pub(super) target_vel: f64,
    pub(super) accel: f64,
}

impl Jog {
    #[inline]
    pub(super) fn step(&mut self, dt: f64) {
        let dv = self.target_vel - self.vel;
        let max = self.accel * dt;
        self.vel += dv.clamp(-max, max);
        self.pos += self.vel * dt;
    }
}
