//! Mass, damping and stiffness matrices of every mode of both layouts (SPEC §2, Eqs. 4 and 10),
//! and the state-space form `ż = Ā z` the integrators, frequency responses and Lyapunov checks share.
//!
//! Coordinates q = (z_s, z_h, z_u); state x = (q, q̇, z_r); input u = (w, 1), held over a step,
//! where the road obeys `ż_r = −a z_r + b w`. The augmented vector is z = (x, u), 9 entries.

use nalgebra::{SMatrix, SVector};

use crate::config::{BumpStops, Config, EndStop, Kind, TyreModel, G};

/// 3×3 matrix over (z_s, z_h, z_u).
pub type Mat3 = SMatrix<f64, 3, 3>;
/// Vector over (z_s, z_h, z_u).
pub type Vec3 = SVector<f64, 3>;
/// Augmented 9×9 system matrix Ā over z = (x, u).
pub type Mat9 = SMatrix<f64, 9, 9>;
/// A linear functional of z.
pub type Row9 = SVector<f64, 9>;
/// The 7-entry state.
pub type State = SVector<f64, 7>;

/// Index of z_s in z.
pub const ZS: usize = 0;
/// Index of z_h.
pub const ZH: usize = 1;
/// Index of z_u.
pub const ZU: usize = 2;
/// Index of ż_s.
pub const VS: usize = 3;
/// Index of ż_h.
pub const VH: usize = 4;
/// Index of ż_u.
pub const VU: usize = 5;
/// Index of z_r.
pub const ZR: usize = 6;
/// Index of the held road input w.
pub const W: usize = 7;
/// Index of the constant input 1.
pub const ONE: usize = 8;
/// State dimension.
pub const NX: usize = 7;

/// The vehicle at rest in its static equilibrium on a road at height `z0` (m): every position
/// z0, every velocity 0. Every force depends on differences of positions, so a road's datum
/// (a measured profile's first height, a harmonic road's phase) moves the vehicle with it
/// instead of starting it with the tyre deflected by z0.
pub fn rest_state(z0: f64) -> [f64; NX] {
    [z0, z0, z0, 0.0, 0.0, 0.0, z0]
}

/// The HVRS node's regime at its stroke limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum StopMode {
    /// HVRS free within |s| < L_h (or no limit).
    Free,
    /// Rigid stop at s = +L_h: node moves with the unsprung mass.
    LockedUpper,
    /// Rigid stop at s = −L_h.
    LockedLower,
    /// Compliant buffer compressed beyond +L_h.
    ContactUpper,
    /// Compliant buffer beyond −L_h.
    ContactLower,
}

/// The tyre's regime: on the road, or in the air (the unilateral tyre only pushes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TyreMode {
    /// In contact: spring k_u and damper c_u on the road.
    Contact,
    /// Airborne: no tyre force; the static wheel load is no longer carried.
    Airborne,
}

/// The main suspension's bump stops on s_d = z_s − z_u at ±L_s.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BumpMode {
    /// |s_d| < L_s (or no bump stops).
    Clear,
    /// Beyond +L_s: the rebound stop (body above the wheel).
    Upper,
    /// Beyond −L_s: the compression stop.
    Lower,
}

/// A linear regime of the plant: the HVRS stop, the tyre contact and the bump stops, each
/// switching at its own events.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Mode {
    /// The HVRS stop.
    pub stop: StopMode,
    /// The tyre.
    pub tyre: TyreMode,
    /// The bump stops.
    pub bump: BumpMode,
}

#[allow(non_upper_case_globals)]
impl Mode {
    /// Everything free, tyre on the road: the paper's linear model.
    pub const Free: Mode = Mode::stop(StopMode::Free);
    /// Rigid stop at s = +L_h.
    pub const LockedUpper: Mode = Mode::stop(StopMode::LockedUpper);
    /// Rigid stop at s = −L_h.
    pub const LockedLower: Mode = Mode::stop(StopMode::LockedLower);
    /// Compliant buffer beyond +L_h.
    pub const ContactUpper: Mode = Mode::stop(StopMode::ContactUpper);
    /// Compliant buffer beyond −L_h.
    pub const ContactLower: Mode = Mode::stop(StopMode::ContactLower);

    /// A stop regime with the tyre on the road and the bump stops clear.
    pub const fn stop(stop: StopMode) -> Mode {
        Mode {
            stop,
            tyre: TyreMode::Contact,
            bump: BumpMode::Clear,
        }
    }

    /// Number of modes (every combination).
    pub const COUNT: usize = 5 * 2 * 3;

    /// Dense index 0..COUNT.
    pub fn index(self) -> usize {
        self.stop as usize + 5 * (self.tyre as usize + 2 * self.bump as usize)
    }

    /// True when the HVRS sits at (or in) its end stop.
    pub fn at_stop(self) -> bool {
        self.stop != StopMode::Free
    }

    /// True when the tyre is off the road.
    pub fn airborne(self) -> bool {
        self.tyre == TyreMode::Airborne
    }

    /// HVRS stop side: +1 upper, −1 lower, 0 free.
    pub fn side(self) -> f64 {
        match self.stop {
            StopMode::LockedUpper | StopMode::ContactUpper => 1.0,
            StopMode::LockedLower | StopMode::ContactLower => -1.0,
            StopMode::Free => 0.0,
        }
    }

    /// Bump-stop side: +1 upper, −1 lower, 0 clear.
    pub fn bump_side(self) -> f64 {
        match self.bump {
            BumpMode::Upper => 1.0,
            BumpMode::Lower => -1.0,
            BumpMode::Clear => 0.0,
        }
    }

    /// True when the node is rigidly locked on its stop.
    pub fn locked(self) -> bool {
        matches!(self.stop, StopMode::LockedUpper | StopMode::LockedLower)
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self.stop {
            StopMode::Free => "free",
            StopMode::LockedUpper => "locked-upper",
            StopMode::LockedLower => "locked-lower",
            StopMode::ContactUpper => "contact-upper",
            StopMode::ContactLower => "contact-lower",
        })?;
        if self.airborne() {
            f.write_str("+airborne")?;
        }
        match self.bump {
            BumpMode::Clear => Ok(()),
            BumpMode::Upper => f.write_str("+bump-upper"),
            BumpMode::Lower => f.write_str("+bump-lower"),
        }
    }
}

/// Second-order form `M q̈ + C q̇ + K q = k_road z_r + c_road ż_r + f_const` of one mode.
#[derive(Debug, Clone, PartialEq)]
pub struct MatrixForm {
    /// Mass matrix with the inerter coupling, kg.
    pub m: Mat3,
    /// Damping matrix, N·s/m.
    pub c: Mat3,
    /// Stiffness matrix, N/m.
    pub k: Mat3,
    /// Force per metre of road height (tyre spring), N/m.
    pub k_road: Vec3,
    /// Force per m/s of road velocity (tyre damper), N·s/m.
    pub c_road: Vec3,
    /// Constant force (compliant stop preload), N.
    pub f_const: Vec3,
    /// Constraint row J (s = J q) when the mode is a rigid lock.
    pub constraint: Option<Vec3>,
}

/// An event that ends a mode: fires when `row · z` becomes positive while `guard · z` (if
/// any) is not negative.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    /// Event function over z.
    pub row: Row9,
    /// The mode entered.
    pub next: Mode,
    /// True for a plastic impact (velocity jump) on entry.
    pub impact: bool,
    /// A second condition that must hold where the row crosses (the tyre lands only where its
    /// deflection and its force are both non-negative).
    pub guard: Option<Row9>,
}

/// Quadratic forms over z for the energy balance: stored energy, road power, dissipation.
#[derive(Debug, Clone, PartialEq)]
pub struct EnergyForms {
    /// Stored energy zᵀ S z (kinetic incl. inerter, springs, tyre), J.
    pub stored: Mat9,
    /// Power the road puts in, zᵀ R z = F_d ż_r, W.
    pub road_power: Mat9,
    /// Power dissipated in c_s, c_h, c_u and the buffer, W.
    pub dissipation: Mat9,
    /// Power dissipated in c_s alone, W (the electrical power).
    pub damper_power: Mat9,
}

/// Everything the integrator needs of one mode at one damping value.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeSystem {
    /// Which mode.
    pub mode: Mode,
    /// Damping used, N·s/m.
    pub c_s: f64,
    /// Augmented system matrix: ż = Ā z (input rows zero).
    pub abar: Mat9,
    /// Sprung-mass acceleration z̈_s, m/s².
    pub body_acc: Row9,
    /// Dynamic tyre load F_d, N.
    pub tyre_load: Row9,
    /// Inertial force F_r on the sprung mass, N.
    pub inertial_force: Row9,
    /// Damper relative velocity v_d, m/s.
    pub damper_velocity: Row9,
    /// Contact force of a rigid stop on the node along +s, N (zero in other modes).
    pub contact_force: Row9,
    /// Events that leave this mode.
    pub events: Vec<Event>,
    /// Energy forms.
    pub energy: EnergyForms,
    /// Mass matrix (for impacts).
    pub mass: Mat3,
}

/// The vehicle + absorber + HVRS + road-filter plant of one configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    /// Layout.
    pub kind: Kind,
    m_s: f64,
    m_h: f64,
    m_u: f64,
    m_r: f64,
    split: f64,
    k_s: f64,
    k_h: f64,
    c_h: f64,
    k_u: f64,
    c_u: f64,
    /// Stroke limit L_h, m.
    pub l_h: f64,
    /// End-stop model.
    pub end_stop: EndStop,
    /// Road filter pole a, 1/s.
    pub road_a: f64,
    /// Road filter gain b.
    pub road_b: f64,
    /// True for the unilateral tyre (it lifts off).
    pub unilateral: bool,
    /// Static tyre force F_st = (m_s + m_h + m_u) g that the tyre carries at rest, N.
    pub static_tyre_force: f64,
    /// Bump stops on s_d, when fitted.
    pub bump_stops: Option<BumpStops>,
}

fn link(i: usize, j: usize, value: f64) -> Mat3 {
    let mut m = Mat3::zeros();
    m[(i, i)] += value;
    m[(j, j)] += value;
    m[(i, j)] -= value;
    m[(j, i)] -= value;
    m
}

fn e(i: usize) -> Row9 {
    let mut r = Row9::zeros();
    r[i] = 1.0;
    r
}

fn sym_outer(a: &Row9, b: &Row9) -> Mat9 {
    (a * b.transpose() + b * a.transpose()) * 0.5
}

impl Plant {
    /// Builds the plant of a validated configuration.
    pub fn new(cfg: &Config) -> Plant {
        let (road_a, road_b) = cfg.road.filter();
        let v = cfg.vehicle;
        Plant {
            kind: cfg.kind,
            m_s: v.m_s,
            m_h: cfg.hvrs.m_h,
            m_u: v.m_u,
            m_r: cfg.absorber.m_r,
            split: cfg.hvrs.inertance_split,
            k_s: v.k_s,
            k_h: cfg.hvrs.k_h,
            c_h: cfg.hvrs.c_h,
            k_u: v.k_u,
            c_u: v.c_u,
            l_h: if cfg.kind == Kind::Hvrs {
                cfg.hvrs.l_h
            } else {
                f64::INFINITY
            },
            end_stop: cfg.hvrs.end_stop,
            road_a,
            road_b,
            unilateral: cfg.tyre == TyreModel::Unilateral,
            static_tyre_force: (v.m_s
                + v.m_u
                + if cfg.kind == Kind::Hvrs {
                    cfg.hvrs.m_h
                } else {
                    0.0
                })
                * G,
            bump_stops: v.bump_stops,
        }
    }

    /// F_d of the tyre on the road, k_u (z_r − z_u) + c_u (ż_r − ż_u), as a row over z (the
    /// road velocity from the road filter).
    fn contact_tyre_load(&self) -> Row9 {
        let mut zr_dot = Row9::zeros();
        zr_dot[ZR] = -self.road_a;
        zr_dot[W] = self.road_b;
        (e(ZR) - e(ZU)) * self.k_u + (zr_dot - e(VU)) * self.c_u
    }

    /// Static tyre deflection F_st / k_u, m.
    pub fn static_deflection(&self) -> f64 {
        self.static_tyre_force / self.k_u
    }

    /// The most events any one mode has: two for a stroke-limited HVRS, two for a unilateral
    /// tyre (landing has two guarded rows), four for bump stops (two per side).
    pub fn max_events(&self) -> usize {
        let stop = if self.has_node() && self.l_h.is_finite() {
            2
        } else {
            0
        };
        stop + 2 * self.unilateral as usize + 4 * self.bump_stops.is_some() as usize
    }

    /// True when some regime change (an event) can happen in a run.
    pub fn has_events(&self) -> bool {
        self.modes().len() > 1
    }

    /// True for the HVRS layout (the node is a degree of freedom).
    pub fn has_node(&self) -> bool {
        self.kind == Kind::Hvrs
    }

    /// Index of the damper's and inerter's lower end: the node (HVRS) or the wheel.
    pub fn damper_lower_end(&self) -> usize {
        if self.has_node() {
            1
        } else {
            2
        }
    }

    /// Keeps a locked node exactly on its stop: s = ±L_h and ṡ = 0 (rounding would otherwise
    /// let it drift off the constraint surface over many steps).
    #[inline]
    pub fn snap(&self, x: &mut State, mode: Mode) {
        if mode.locked() {
            x[VH] = x[VU];
            x[ZH] = x[ZU] + mode.side() * self.l_h;
        }
    }

    /// Modes this plant can be in: every combination of its HVRS stop, tyre and bump-stop
    /// regimes.
    pub fn modes(&self) -> Vec<Mode> {
        let stops: &[StopMode] = if !self.has_node() || self.l_h.is_infinite() {
            &[StopMode::Free]
        } else {
            match self.end_stop {
                EndStop::Rigid => &[StopMode::Free, StopMode::LockedUpper, StopMode::LockedLower],
                EndStop::Compliant { .. } => &[
                    StopMode::Free,
                    StopMode::ContactUpper,
                    StopMode::ContactLower,
                ],
            }
        };
        let tyres: &[TyreMode] = if self.unilateral {
            &[TyreMode::Contact, TyreMode::Airborne]
        } else {
            &[TyreMode::Contact]
        };
        let bumps: &[BumpMode] = if self.bump_stops.is_some() {
            &[BumpMode::Clear, BumpMode::Upper, BumpMode::Lower]
        } else {
            &[BumpMode::Clear]
        };
        let mut out = Vec::with_capacity(stops.len() * tyres.len() * bumps.len());
        for &bump in bumps {
            for &tyre in tyres {
                for &stop in stops {
                    out.push(Mode { stop, tyre, bump });
                }
            }
        }
        out
    }

    /// M, C, K and road terms of a mode at damping c_s (Eq. 4 or Eq. 10 plus the stop).
    pub fn matrix_form(&self, mode: Mode, c_s: f64) -> MatrixForm {
        // Airborne, the tyre carries nothing: no spring, damper or road term, and the static
        // load it carried (F_st, balanced in these equilibrium coordinates) is missing.
        let on_road = !mode.airborne();
        let (k_u, c_u) = if on_road {
            (self.k_u, self.c_u)
        } else {
            (0.0, 0.0)
        };
        let mut k_road = Vec3::zeros();
        k_road[2] = k_u;
        let mut c_road = Vec3::zeros();
        c_road[2] = c_u;
        let mut f_const = Vec3::zeros();
        if !on_road {
            f_const[2] -= self.static_tyre_force;
        }
        let tyre = |v: f64| {
            let mut m = Mat3::zeros();
            m[(2, 2)] = v;
            m
        };
        // A bump stop beyond ±L_s: spring and damper between body and wheel, the spring's
        // force −k (s_d − side·L_s) giving a preload +side·k·L_s on the body.
        let bump = |k: &mut Mat3, c: &mut Mat3, f: &mut Vec3| {
            if let (Some(b), true) = (self.bump_stops, mode.bump != BumpMode::Clear) {
                *k += link(0, 2, b.k);
                *c += link(0, 2, b.c);
                let pre = mode.bump_side() * b.k * b.l_s;
                f[0] += pre;
                f[2] -= pre;
            }
        };
        if !self.has_node() {
            // Eq. 4; the unused node row is a unit mass with no forces, so it stays at rest.
            let mut m = link(0, 2, self.m_r);
            m[(0, 0)] += self.m_s;
            m[(2, 2)] += self.m_u;
            m[(1, 1)] = 1.0;
            let mut c = link(0, 2, c_s) + tyre(c_u);
            let mut k = link(0, 2, self.k_s) + tyre(k_u);
            bump(&mut k, &mut c, &mut f_const);
            return MatrixForm {
                m,
                c,
                k,
                k_road,
                c_road,
                f_const,
                constraint: None,
            };
        }
        // Eq. 10 with the inertance split: (1−α) m_r between body and node, α m_r body–wheel.
        let mut m = link(0, 1, (1.0 - self.split) * self.m_r) + link(0, 2, self.split * self.m_r);
        m[(0, 0)] += self.m_s;
        m[(1, 1)] += self.m_h;
        m[(2, 2)] += self.m_u;
        let mut c = link(0, 1, c_s) + link(1, 2, self.c_h) + tyre(c_u);
        let mut k = link(0, 2, self.k_s) + link(1, 2, self.k_h) + tyre(k_u);
        bump(&mut k, &mut c, &mut f_const);
        let mut constraint = None;
        match mode.stop {
            StopMode::Free => {}
            StopMode::LockedUpper | StopMode::LockedLower => {
                constraint = Some(Vec3::new(0.0, 1.0, -1.0))
            }
            StopMode::ContactUpper | StopMode::ContactLower => {
                if let EndStop::Compliant { k_stop, c_stop } = self.end_stop {
                    k += link(1, 2, k_stop);
                    c += link(1, 2, c_stop);
                    // Buffer force −k_stop (s − side·L_h) on the node: preload +side·k_stop·L_h.
                    let pre = mode.side() * k_stop * self.l_h;
                    f_const[1] += pre;
                    f_const[2] -= pre;
                }
            }
        }
        MatrixForm {
            m,
            c,
            k,
            k_road,
            c_road,
            f_const,
            constraint,
        }
    }

    /// The forces of a mode as rows over z: f = F z (3×9).
    fn force_rows(&self, f: &MatrixForm) -> SMatrix<f64, 3, 9> {
        let mut rows = SMatrix::<f64, 3, 9>::zeros();
        for i in 0..3 {
            for j in 0..3 {
                rows[(i, j)] = -f.k[(i, j)];
                rows[(i, 3 + j)] = -f.c[(i, j)];
            }
            rows[(i, ZR)] = f.k_road[i] - f.c_road[i] * self.road_a;
            rows[(i, W)] = f.c_road[i] * self.road_b;
            rows[(i, ONE)] = f.f_const[i];
        }
        rows
    }

    /// The complete state-space description of a mode at damping c_s.
    pub fn mode_system(&self, mode: Mode, c_s: f64) -> ModeSystem {
        let form = self.matrix_form(mode, c_s);
        let minv = form.m.try_inverse().unwrap_or_else(Mat3::identity);
        let forces = self.force_rows(&form);
        let mut acc = minv * forces;
        let mut contact_force = Row9::zeros();
        if let Some(j) = form.constraint {
            // a = M⁻¹(f + Jᵀλ), J a = 0 ⇒ λ = −J M⁻¹ f / (J M⁻¹ Jᵀ).
            let jmj = (j.transpose() * minv * j)[(0, 0)];
            let lam = -(j.transpose() * acc) / jmj;
            contact_force = lam.transpose();
            acc += (minv * j) * lam;
        }
        let mut abar = Mat9::zeros();
        for i in 0..3 {
            abar[(i, 3 + i)] = 1.0;
            for c in 0..9 {
                abar[(3 + i, c)] = acc[(i, c)];
            }
        }
        if !self.has_node() {
            abar[(ZH, VH)] = 0.0;
            for c in 0..9 {
                abar[(VH, c)] = 0.0;
            }
        }
        abar[(ZR, ZR)] = -self.road_a;
        abar[(ZR, W)] = self.road_b;

        let row = |i: usize| -> Row9 { abar.row(i).transpose() };
        let lower = self.damper_lower_end();
        let body_acc = row(VS);
        let zr_dot = row(ZR);
        // The dynamic tyre load F_d (the tyre force less F_st): −F_st while airborne.
        let tyre_load = if mode.airborne() {
            e(ONE) * -self.static_tyre_force
        } else {
            self.contact_tyre_load()
        };
        let inertial_force = if self.has_node() {
            (row(VH) - row(VS)) * ((1.0 - self.split) * self.m_r)
                + (row(VU) - row(VS)) * (self.split * self.m_r)
        } else {
            (row(VU) - row(VS)) * self.m_r
        };
        let damper_velocity = e(3 + lower) - e(VS);

        let events = self.events(mode, &contact_force);
        let energy = self.energy_forms(&form, c_s, &tyre_load, &zr_dot, &damper_velocity, mode);
        ModeSystem {
            mode,
            c_s,
            abar,
            body_acc,
            tyre_load,
            inertial_force,
            damper_velocity,
            contact_force,
            events,
            energy,
            mass: form.m,
        }
    }

    /// The events that leave a mode: those of its HVRS stop, its tyre and its bump stops, each
    /// entering the mode with that one regime changed.
    fn events(&self, mode: Mode, contact_force: &Row9) -> Vec<Event> {
        let mut out = Vec::new();
        let ev = |row: Row9, next: Mode, impact: bool| Event {
            row,
            next,
            impact,
            guard: None,
        };
        if self.has_node() && self.l_h.is_finite() {
            let s = e(ZH) - e(ZU);
            let l = e(ONE) * self.l_h;
            let rigid = matches!(self.end_stop, EndStop::Rigid);
            let to = |stop: StopMode| Mode { stop, ..mode };
            match mode.stop {
                StopMode::Free if rigid => {
                    out.push(ev(s - l, to(StopMode::LockedUpper), true));
                    out.push(ev(-s - l, to(StopMode::LockedLower), true));
                }
                StopMode::Free => {
                    out.push(ev(s - l, to(StopMode::ContactUpper), false));
                    out.push(ev(-s - l, to(StopMode::ContactLower), false));
                }
                // The stop can only push: it lets go when the contact force would have to pull.
                StopMode::LockedUpper => out.push(ev(*contact_force, to(StopMode::Free), false)),
                StopMode::LockedLower => out.push(ev(-contact_force, to(StopMode::Free), false)),
                StopMode::ContactUpper => out.push(ev(l - s, to(StopMode::Free), false)),
                StopMode::ContactLower => out.push(ev(s + l, to(StopMode::Free), false)),
            }
        }
        if self.unilateral {
            let to = |tyre: TyreMode| Mode { tyre, ..mode };
            // The tyre pushes only: in contact while its deflection δ = δ_st + z_r − z_u and its
            // force k_u δ + c_u δ̇ are both non-negative (SPEC §2).
            let deflection = e(ZR) - e(ZU) + e(ONE) * self.static_deflection();
            let force = self.contact_tyre_load() + e(ONE) * self.static_tyre_force;
            match mode.tyre {
                // Lift-off when the force would pull (with c_u > 0 it does before δ reaches 0).
                TyreMode::Contact => out.push(ev(-force, to(TyreMode::Airborne), false)),
                // Landing where both turn non-negative, whichever comes last.
                TyreMode::Airborne => {
                    out.push(Event {
                        guard: Some(force),
                        ..ev(deflection, to(TyreMode::Contact), false)
                    });
                    out.push(Event {
                        guard: Some(deflection),
                        ..ev(force, to(TyreMode::Contact), false)
                    });
                }
            }
        }
        if let Some(b) = self.bump_stops {
            // A stop pushes only, like the tyre: on it while its penetration p = ±s_d − L_s and
            // its force k p + c ṗ are both non-negative.
            let sd = e(ZS) - e(ZU);
            let vd = e(VS) - e(VU);
            let l = e(ONE) * b.l_s;
            let to = |bump: BumpMode| Mode { bump, ..mode };
            let pen = |side: f64| sd * side - l;
            let force = |side: f64| pen(side) * b.k + vd * (side * b.c);
            match mode.bump {
                BumpMode::Clear => {
                    for (side, next) in [(1.0, BumpMode::Upper), (-1.0, BumpMode::Lower)] {
                        out.push(Event {
                            guard: Some(force(side)),
                            ..ev(pen(side), to(next), false)
                        });
                        out.push(Event {
                            guard: Some(pen(side)),
                            ..ev(force(side), to(next), false)
                        });
                    }
                }
                BumpMode::Upper => out.push(ev(-force(1.0), to(BumpMode::Clear), false)),
                BumpMode::Lower => out.push(ev(-force(-1.0), to(BumpMode::Clear), false)),
            }
        }
        out
    }

    fn energy_forms(
        &self,
        form: &MatrixForm,
        c_s: f64,
        tyre_load: &Row9,
        zr_dot: &Row9,
        damper_velocity: &Row9,
        mode: Mode,
    ) -> EnergyForms {
        let mut stored = Mat9::zeros();
        for i in 0..3 {
            for j in 0..3 {
                stored[(3 + i, 3 + j)] = 0.5 * form.m[(i, j)];
            }
        }
        if !self.has_node() {
            stored[(VH, VH)] = 0.0;
        }
        let d_s = e(ZS) - e(ZU);
        let d_h = e(ZH) - e(ZU);
        let d_t = e(ZR) - e(ZU);
        stored += d_s * d_s.transpose() * (0.5 * self.k_s);
        let v_h = e(VH) - e(VU);
        let v_t = zr_dot - e(VU);
        let mut dissipation = damper_velocity * damper_velocity.transpose() * c_s;
        if mode.airborne() {
            // The tyre's true energy is zero in the air; continuous with ½ k_u d_t² at the
            // contact surface d_t = −δ_st: −F_st d_t − ½ k_u δ_st² (its road power is then
            // F_d ż_r with F_d = −F_st, as the tyre-load row says).
            let d = self.static_deflection();
            stored += sym_outer(&d_t, &e(ONE)) * -self.static_tyre_force
                + e(ONE) * e(ONE).transpose() * (-0.5 * self.k_u * d * d);
        } else {
            stored += d_t * d_t.transpose() * (0.5 * self.k_u);
            dissipation += v_t * v_t.transpose() * self.c_u;
        }
        if let (Some(b), true) = (self.bump_stops, mode.bump != BumpMode::Clear) {
            let gap = d_s - e(ONE) * (mode.bump_side() * b.l_s);
            let v_s = e(VS) - e(VU);
            stored += gap * gap.transpose() * (0.5 * b.k);
            dissipation += v_s * v_s.transpose() * b.c;
        }
        if self.has_node() {
            stored += d_h * d_h.transpose() * (0.5 * self.k_h);
            dissipation += v_h * v_h.transpose() * self.c_h;
            if let (
                EndStop::Compliant { k_stop, c_stop },
                StopMode::ContactUpper | StopMode::ContactLower,
            ) = (self.end_stop, mode.stop)
            {
                let gap = d_h - e(ONE) * (mode.side() * self.l_h);
                stored += gap * gap.transpose() * (0.5 * k_stop);
                dissipation += v_h * v_h.transpose() * c_stop;
            }
        }
        EnergyForms {
            stored,
            road_power: sym_outer(tyre_load, zr_dot),
            damper_power: damper_velocity * damper_velocity.transpose() * c_s,
            dissipation,
        }
    }
}

/// Plastic impact of the node on its stop (SPEC §2): the impulse P along J = (0, 1, −1) that
/// stops the relative velocity, through the full inerter-coupled mass matrix, so the sprung mass
/// jumps too. Returns (velocities after, impulse P in N·s, kinetic energy lost in J).
pub fn plastic_impact(mass: &Mat3, v: &Vec3) -> (Vec3, f64, f64) {
    let j = Vec3::new(0.0, 1.0, -1.0);
    let minv = mass.try_inverse().unwrap_or_else(Mat3::identity);
    let mj = minv * j;
    let jmj = j.dot(&mj);
    let jv = j.dot(v);
    let p = -jv / jmj;
    (v + mj * p, p, 0.5 * jv * jv / jmj)
}
