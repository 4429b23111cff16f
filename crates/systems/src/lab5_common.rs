//! What the two lab 5 systems share ([`crate::lab5_trailer`], the slip tire, and
//! [`crate::lab5_trailer_noslip`]): the parameter sets and their computations, the engine side's
//! values from the spec ([`Params::physical`]), and the MJCF's joints, map and forces.

use serde::Deserialize;
use std::f64::consts::PI;
use xval::{edit, CodeValue, EngineJoint, EngineMap, HarnessError, JointKind, Lit, Num};

/// Which printed parameter computation a set follows.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Set {
    /// The handout's Matlab lines (14892–14903); `U` in m/s.
    Handout,
    /// The Mathematica panel's entries, converted by `process` (15437–15450); `U` in km/hr.
    Code,
}

/// One parameter set, as entered (spec "Parameters").
/// Generic over the number type so the diagnosis sees each number as a named leaf.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[serde(bound(deserialize = "N: Deserialize<'de>"))]
pub struct Params<N = f64> {
    pub set: Set,
    /// Forward speed: m/s (`handout`, `U=50*.45`) or km/hr (`code`, control `u`).
    #[serde(rename = "U")]
    pub u: N,
    /// Trailer mass [kg].
    pub m: N,
    /// Trailer length [m].
    #[serde(rename = "L")]
    pub l: N,
    /// a/b ratio (`ab` / `abRatio`).
    pub ab: N,
    /// Inertia gain (`gain` / `IgGain`).
    pub gain: N,
    /// Cornering stiffness of the rear tire [N/rad].
    #[serde(rename = "Ct")]
    pub ct: N,
    /// Spring frequency [Hz]: k = m (2 pi f)^2 (handout: 2, 14902; code: control `f`).
    pub f: N,
    /// No-slip penalty factor N (used by `lab5_trailer_noslip` only: the lateral damper at the
    /// axle is N Ct / U). Absent in the slip runs.
    #[serde(rename = "N", default)]
    pub n: Option<N>,
}

/// The values the stages and the engine use.
#[derive(Debug, Clone, Copy)]
pub struct Data<N = f64> {
    pub u: N,
    pub m: N,
    pub a: N,
    pub b: N,
    pub l: N,
    pub ig: N,
    pub ct: N,
    pub k: N,
}

/// `2*pi`, typed once: inside a form over `N`, `f64 * f64` would resolve to `f64 * N`.
const TWO_PI: f64 = 2.0 * PI;

impl<N: Num> Params<N>
where
    f64: Lit<N>,
{
    /// The set's own computation (module doc).
    pub fn data(&self) -> Data<N> {
        match self.set {
            Set::Handout => self.handout(),
            Set::Code => self.process(),
        }
    }
    /// ```matlab
    /// U=50*.45;  m=1800/2.2;  L=7*.3048;  ab=.85;      (14893-14896)
    /// b=L/(1+ab);  a=L-b;  I=gain*m*a*b;               (14897-14899)
    /// C_t=210.*4.448*180/pi;  k=m*(2*pi*2)^2;          (14901-14902)
    /// ```
    /// (the entries are the set's; `f` = 2 gives the printed `(2*pi*2)`).
    pub fn handout(&self) -> Data<N> {
        let (u, m, l, ab, gain, c_t) = (self.u, self.m, self.l, self.ab, self.gain, self.ct);
        let b = l / (1.0 + ab);
        let a = l - b;
        let i = gain * m * a * b;
        let k = m * (TWO_PI * self.f).powi(2);
        Data { u, m, a, b, l: a + b, ig: i, ct: c_t, k }
    }
    /// ```mathematica
    /// Module[{b = 1./(1 + abRatio), a, k = m*(2.*Pi*f)^2, u0 = uu0*1000/3600., ...},
    /// a = L - b;
    /// Ig = IgGain m a b;                               (15437-15450)
    /// ```
    /// `uu0` in km/hr: the code set's `U`, the handout's U x 3.6 (the same speed entered in the
    /// panel's unit).
    pub fn process(&self) -> Data<N> {
        let uu0 = match self.set {
            Set::Code => self.u,
            Set::Handout => self.u * 3.6,
        };
        let (m, l, ab_ratio, ig_gain, c, f) = (self.m, self.l, self.ab, self.gain, self.ct, self.f);
        let b = 1. / (1. + ab_ratio);
        let k = m * (TWO_PI * f).powi(2);
        let u0 = uu0 * 1000. / 3600.;
        let a = l - b;
        let ig = ig_gain * m * a * b;
        Data { u: u0, m, a, b, l: a + b, ig, ct: c, k }
    }
}

impl Params {
    /// Checks shared by both trailer systems.
    pub fn check(&self) -> Result<(), String> {
        for (which, d) in [("the set's", self.data()), ("process's", self.process())] {
            if !(d.a > 0.0 && d.b > 0.0) {
                return Err(format!(
                    "{which} geometry needs a = L - b > 0 and b > 0 (the hitch ahead of the c.g.), got a = {}, b = {}",
                    d.a, d.b
                ));
            }
        }
        Ok(())
    }
}

/// What an a/b code value is compared with: the ratio the set gives, not a model value.
const AB_GIVEN: &str =
    "the a/b ratio the parameter set gives (`ab`, the panel's `abRatio`): the ratio the spec says the code takes as input";

impl Params {
    /// The engine side's values, from the spec's description of the set, computed apart from the
    /// notes' code (`handout`, `process`) in expressions of its own, so an error in that code shows
    /// in the stages that use it and in [`Params::code_values`] instead of moving the model:
    /// - `handout`: the trailer of length L with a/b = ab (L = a + b), Ig = gain m a b, k = m (2 pi f)^2;
    /// - `code`: the spec defines the set by the panel's entries as `process` converts them
    ///   (its "Set code_default" table): U from km/hr, b = 1/(1 + abRatio) m, a = L - b.
    pub fn physical(&self) -> Data {
        let (m, l, ab) = (self.m, self.l, self.ab);
        let (u, a, b) = match self.set {
            Set::Handout => {
                let b = l / (1.0 + ab);
                (self.u, ab * b, b)
            }
            Set::Code => {
                let b = 1.0 / (1.0 + ab);
                (self.u / 3.6, l - b, b)
            }
        };
        let omega = 2.0 * PI * self.f;
        Data { u, m, a, b, l, ig: self.gain * m * a * b, ct: self.ct, k: m * omega * omega }
    }

    /// The values the notes' code derives (the set's own computation, and `process`, which the
    /// `code.process` stage uses on every set) beside the engine's, and the ratio a/b of each
    /// computation's geometry against the a/b ratio it is given.
    pub fn code_values(&self) -> Vec<CodeValue> {
        let (d, e, pr) = (self.data(), self.physical(), self.process());
        let own = match self.set {
            Set::Handout => "14897-14902",
            Set::Code => "15437-15450",
        };
        vec![
            CodeValue { name: "b", seed_lines: own, unit: "m", code: d.b, spec: e.b, against: None },
            CodeValue { name: "a", seed_lines: own, unit: "m", code: d.a, spec: e.a, against: None },
            CodeValue { name: "Ig", seed_lines: own, unit: "kg m^2", code: d.ig, spec: e.ig, against: None },
            CodeValue { name: "k", seed_lines: own, unit: "N/m", code: d.k, spec: e.k, against: None },
            CodeValue { name: "U", seed_lines: own, unit: "m/s", code: d.u, spec: e.u, against: None },
            CodeValue {
                name: "a/b of the set's geometry (against ab)",
                seed_lines: own,
                unit: "-",
                code: d.a / d.b,
                spec: self.ab,
                against: Some(AB_GIVEN),
            },
            CodeValue {
                name: "a/b of process's geometry, the code.process stage's (against abRatio)",
                seed_lines: "15440, 15448",
                unit: "-",
                code: pr.a / pr.b,
                spec: self.ab,
                against: Some(AB_GIVEN),
            },
        ]
    }
}

/// The engine's joints, in the MJCF's order (qpos = (y, th), qvel = (y', r)).
pub static JOINTS: [EngineJoint; 2] =
    [EngineJoint { joint: "hitch_y", kind: JointKind::Slide }, EngineJoint { joint: "yaw", kind: JointKind::Hinge }];

/// (y, th, y', r) of an engine state.
pub fn engine_state(map: &EngineMap, qpos: &[f64], qvel: &[f64]) -> (f64, f64, f64, f64) {
    (qpos[map.extra_qpos[0]], qpos[map.extra_qpos[1]], qvel[map.extra_dof[0]], qvel[map.extra_dof[1]])
}

/// The axle's velocity over the ground along the trailer's body y and x (spec).
pub fn axle_velocity<N: Num>(d: &Data<N>, th: N, yd: N, r: N) -> (N, N)
where
    f64: Lit<N>,
{
    let (s, c) = (th.sin(), th.cos());
    (-d.u * s + yd * c - d.l * r, d.u * c + yd * s)
}

/// Generalized forces (on hitch_y, yaw) of a lateral force `ft` along body +y at the axle.
pub fn axle_qfrc<N: Num>(d: &Data<N>, th: N, ft: N) -> [N; 2]
where
    f64: Lit<N>,
{
    [ft * th.cos(), -d.l * ft]
}

/// Configures the shared MJCF for a set's data.
pub fn configure(d: &Data, m: &mut mujoco::Model) -> Result<(), HarnessError> {
    edit::body_mass(m, "trailer", d.m)?;
    edit::body_ipos(m, "trailer", [-d.a, 0.0, 0.0])?;
    edit::body_inertia(m, "trailer", [d.ig, d.ig, d.ig])?;
    edit::joint_spring(m, "hitch_y", d.k, 0.0)?;
    edit::site_pos(m, "axle", [-d.l, 0.0, 0.0])?;
    Ok(())
}

/// The exact model (`project`) in engine coordinates: (y'', th'') from (y, th, r) (the velocity
/// terms cancel but m a sin th r^2; y' does not enter), with the
/// lateral force at the axle `ft`, for a state and the hitch spring (module doc).
pub fn lagrange_acc<N: Num>(d: &Data<N>, y: N, th: N, r: N, ft: N) -> (N, N)
where
    f64: Lit<N>,
{
    let (s, c) = (th.sin(), th.cos());
    let (m, a) = (d.m, d.a);
    let m11 = m;
    let m12 = -m * a * c;
    let m22 = m * a * a + d.ig;
    let q = axle_qfrc(d, th, ft);
    let rhs1 = -d.k * y + q[0] - m * a * s * r * r;
    let rhs2 = q[1];
    let det = m11 * m22 - m12 * m12;
    ((m22 * rhs1 - m12 * rhs2) / det, (m11 * rhs2 - m12 * rhs1) / det)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub fn handout(gain: f64) -> Params {
        Params {
            set: Set::Handout,
            u: 22.5,
            m: 1800.0 / 2.2,
            l: 7.0 * 0.3048,
            ab: 0.85,
            gain,
            ct: 210.0 * 4.448 * 180.0 / PI,
            f: 2.0,
            n: None,
        }
    }
    pub fn code(gain: f64) -> Params {
        Params { set: Set::Code, u: 79.2, f: 1.0, ..handout(gain) }
    }

    /// The engine side does not move with the notes' code: on every set of both data files the
    /// code values are what the spec gives, but for the a/b ratios of `process`'s geometry (the
    /// notes' `b = 1./(1 + abRatio)` lacks L); a planted geometry error in the code's values
    /// changes the code values, not the engine's.
    #[test]
    fn the_engine_side_is_the_specs_and_the_code_values_name_the_ratio() {
        for id in ["lab5_trailer", "lab5_trailer_noslip"] {
            let cfg = xval::data::config::SystemConfig::load(&crate::data_dir().join(format!("{id}.toml"))).unwrap();
            for (name, table) in &cfg.params {
                let p: Params = table.clone().try_into().unwrap();
                for v in p.code_values() {
                    let off = (v.code - v.spec).abs() > 1e-12 * v.spec.abs();
                    let expected = v.name.starts_with("a/b of process") || (p.set == Set::Code && v.name.starts_with("a/b of the set"));
                    assert_eq!(off, expected, "{id} {name}: {v:?}");
                }
            }
        }
        let p = handout(1.0);
        let (clean, engine) = (p.data(), p.physical());
        let mut planted = clean;
        planted.a = planted.l + planted.b;
        let off: Vec<&str> = [("a", planted.a, engine.a), ("b", planted.b, engine.b)]
            .iter()
            .filter(|(_, c, s)| (c - s).abs() > 1e-12 * s.abs())
            .map(|(n, ..)| *n)
            .collect();
        assert_eq!(off, ["a"]);
        assert_eq!(p.physical().a, engine.a, "the engine's value is computed from the set, not from the code's data");
    }
}
