//! The velocity map of a model's enforced coordinate couplers (`q_dep = f(q_indep)`, OpenSim's
//! CoordinateCouplerConstraint), and moment arms along it as OpenSim's `computeMomentArm`.
//!
//! Couplers form chains (a dependent may be the independent of another coupler); each chain's
//! first independent coordinate is its *root*. On the constraint manifold every coordinate's
//! speed is `u_k = c_k u_root(k)` with `c_root = 1` and `c_dep = f'(q_indep) c_indep`: the
//! coupling factors. A coordinate that is in no coupler is its own root.
//!
//! OpenSim's `MomentArmSolver` computes a moment arm about coordinate k as `C^T g`, where `g`
//! is the generalized force of a unit tension (talus's partial moment arms `-dL/dq`, one per
//! speed, [`crate::path_kinematics`]) and `C` the speeds after lighting up `u_k = 1` and
//! projecting onto the constraints (`projectU`), divided by the projected `u_k`. Any
//! projection of `e_k` onto the manifold is a multiple of the root's tangent, so
//! `C_j = c_j / c_k` for the coordinates j of k's chain and 0 elsewhere:
//! `r_k = (sum_(j in chain) c_j g_j) / c_k`, the derivative of `-L` along the constraint
//! per unit change of `q_k`. About an independent root this is `g_root + sum f' g_dep`;
//! about a dependent coordinate it is the root's value divided by `c_k` (not a number where
//! `c_k = 0`, as OpenSim's 0/0). Without enforced couplers it is `g`.

use talus_model::{CoordId, Mobilizer, Model};

/// The enforced couplers of a model arranged along their chains.
#[derive(Debug, Clone)]
pub(crate) struct CouplerPlan {
    /// Indices into `model.couplers()` of the enforced couplers, each after the one (if any)
    /// whose dependent is its independent coordinate.
    pub(crate) order: Vec<usize>,
    /// Per coordinate, its chain's column: its own if it is independent, its chain's root's
    /// if it is dependent (columns number the independent coordinates, in q order).
    pub(crate) column: Vec<usize>,
    /// Number of independent coordinates.
    pub(crate) ni: usize,
}

/// Orders the enforced couplers along their chains (independent before dependent) and numbers
/// the independent coordinates. `Err` says why the couplers cannot be honoured: a coordinate
/// whose speed is not its rate (Ball, Free joints), a coordinate coupled to itself or the
/// dependent of two couplers, a loop.
pub(crate) fn coupler_plan(model: &Model) -> Result<CouplerPlan, String> {
    let nq = model.nq();
    let couplers = model.couplers();
    let enforced: Vec<usize> = (0..couplers.len())
        .filter(|&i| couplers[i].enforced)
        .collect();
    let name = |c: CoordId| &model.coordinate(c).name;
    let mut dep_of: Vec<Option<usize>> = vec![None; nq];
    for &ci in &enforced {
        let cp = &couplers[ci];
        for c in [cp.independent, cp.dependent] {
            let joint = &model.joints()[model.coordinate(c).joint.index()];
            if joint.mobilizer != Mobilizer::FunctionBased {
                return Err(format!(
                    "coupler '{}': coordinate '{}' belongs to {:?} joint '{}', whose speeds are \
                     not coordinate rates",
                    cp.name,
                    name(c),
                    joint.joint_type,
                    joint.name
                ));
            }
        }
        if cp.dependent == cp.independent {
            return Err(format!(
                "coupler '{}' couples '{}' to itself",
                cp.name,
                name(cp.dependent)
            ));
        }
        if let Some(prev) = dep_of[cp.dependent.index()].replace(ci) {
            return Err(format!(
                "coordinate '{}' is the dependent of couplers '{}' and '{}'",
                name(cp.dependent),
                couplers[prev].name,
                cp.name
            ));
        }
    }
    let mut by_depth = Vec::with_capacity(enforced.len());
    for &ci in &enforced {
        let mut depth = 0usize;
        let mut c = couplers[ci].independent;
        while let Some(up) = dep_of[c.index()] {
            depth += 1;
            if depth > enforced.len() {
                return Err(format!(
                    "couplers form a loop through '{}'",
                    couplers[ci].name
                ));
            }
            c = couplers[up].independent;
        }
        by_depth.push((depth, ci));
    }
    by_depth.sort_unstable();
    let order: Vec<usize> = by_depth.into_iter().map(|(_, ci)| ci).collect();
    let mut column = vec![usize::MAX; nq];
    let mut ni = 0;
    for (k, d) in dep_of.iter().enumerate() {
        if d.is_none() {
            column[k] = ni;
            ni += 1;
        }
    }
    for &ci in &order {
        let cp = &couplers[ci];
        column[cp.dependent.index()] = column[cp.independent.index()];
    }
    Ok(CouplerPlan { order, column, ni })
}

/// The coupling factors of a model's enforced couplers at a pose, and moment arms along the
/// constraint (module doc). Made once per model ([`Coupling::new`]), updated per pose
/// ([`Coupling::update`]); allocates nothing after it is made.
#[derive(Debug, Clone)]
pub struct Coupling {
    plan: Result<CouplerPlan, String>,
    /// `c_k = du_k / du_root(k)` per coordinate (1 for independent ones).
    factor: Vec<f64>,
    /// Per chain column, `sum c_j g_j` (scratch).
    sums: Vec<f64>,
}

impl Coupling {
    /// The plan of `model`'s enforced couplers; factors 1 until [`Coupling::update`].
    pub fn new(model: &Model) -> Self {
        let plan = coupler_plan(model);
        let ni = plan.as_ref().map_or(0, |p| p.ni);
        Self {
            plan,
            factor: vec![1.0; model.nq()],
            sums: vec![0.0; ni],
        }
    }

    /// Why the couplers cannot be honoured (then [`Coupling::moment_arms_along`] leaves the
    /// partial moment arms as they are), or `None`.
    pub fn error(&self) -> Option<&str> {
        self.plan.as_ref().err().map(String::as_str)
    }

    /// Whether the model has enforced couplers that can be honoured.
    pub fn is_active(&self) -> bool {
        self.plan.as_ref().is_ok_and(|p| !p.order.is_empty())
    }

    /// The coupling factors `c_k` (1 for independent coordinates; as of the last update).
    pub fn factors(&self) -> &[f64] {
        &self.factor
    }

    /// The coupling factors at `q` (rad or m, q order; dependents as given, only the
    /// independents' values enter the factors).
    ///
    /// # Panics
    /// If `q` does not have one entry per coordinate.
    #[track_caller]
    pub fn update(&mut self, model: &Model, q: &[f64]) {
        self.update_with(model, q, None);
    }

    /// [`Coupling::update`], and with speeds `u` the velocity-product part of each
    /// coordinate's acceleration into `acc` (`udot = c udot_root + acc`; `acc_dep = f'
    /// acc_indep + f'' u_indep^2`, 0 for independent coordinates).
    pub(crate) fn update_with(
        &mut self,
        model: &Model,
        q: &[f64],
        mut speeds: Option<(&[f64], &mut [f64])>,
    ) {
        assert_eq!(
            q.len(),
            self.factor.len(),
            "q needs one entry per coordinate"
        );
        self.factor.fill(1.0);
        if let Some((_, acc)) = speeds.as_mut() {
            acc.fill(0.0);
        }
        let Ok(plan) = &self.plan else { return };
        for &ci in &plan.order {
            let cp = &model.couplers()[ci];
            let (i, d) = (cp.independent.index(), cp.dependent.index());
            let (_, d1, d2) = cp.function.eval(q[i]);
            self.factor[d] = d1 * self.factor[i];
            if let Some((u, acc)) = speeds.as_mut() {
                acc[d] = d1 * acc[i] + d2 * u[i] * u[i];
            }
        }
    }

    /// Sets every enforced coupler's dependent coordinate in `q` from its independent one,
    /// along the chains (a dependent that is another coupler's independent first), whatever
    /// order the model declares them in. With couplers that cannot be honoured
    /// ([`Coupling::error`]), in the model's order.
    ///
    /// # Panics
    /// If `q` does not have one entry per coordinate.
    #[track_caller]
    pub fn satisfy(&self, model: &Model, q: &mut [f64]) {
        assert_eq!(
            q.len(),
            self.factor.len(),
            "q needs one entry per coordinate"
        );
        let couplers = model.couplers();
        let mut set = |ci: usize| {
            let cp = &couplers[ci];
            q[cp.dependent.index()] = cp.function.value(q[cp.independent.index()]);
        };
        match &self.plan {
            Ok(plan) => plan.order.iter().for_each(|&ci| set(ci)),
            Err(_) => (0..couplers.len())
                .filter(|&ci| couplers[ci].enforced)
                .for_each(set),
        }
    }

    /// Per coordinate, its chain's number (the coordinates that move together on the
    /// couplers share it; a coordinate in no coupler has its own), or `None` when the couplers
    /// cannot be honoured.
    pub fn chains(&self) -> Option<&[usize]> {
        self.plan.as_ref().ok().map(|p| p.column.as_slice())
    }

    /// The plan (for forward dynamics).
    pub(crate) fn plan(&self) -> &Result<CouplerPlan, String> {
        &self.plan
    }

    /// Turns partial moment arms `g` (one per speed, [`crate::path_kinematics_into`]) into
    /// moment arms along the constraint, in place, at the pose of the last
    /// [`Coupling::update`] (module doc; NaN about a dependent coordinate whose factor is 0).
    /// Coordinates in no coupler keep their value; so does everything when the couplers
    /// cannot be honoured ([`Coupling::error`]).
    ///
    /// # Panics
    /// If `arms` does not have one entry per coordinate.
    #[track_caller]
    pub fn moment_arms_along(&mut self, arms: &mut [f64]) {
        assert_eq!(
            arms.len(),
            self.factor.len(),
            "arms needs one entry per coordinate"
        );
        let Ok(plan) = &self.plan else { return };
        if plan.order.is_empty() {
            return;
        }
        self.sums.fill(0.0);
        for (k, g) in arms.iter().enumerate() {
            self.sums[plan.column[k]] += self.factor[k] * g;
        }
        for (k, r) in arms.iter_mut().enumerate() {
            let c = self.factor[k];
            *r = if c == 0.0 {
                f64::NAN
            } else {
                self.sums[plan.column[k]] / c
            };
        }
    }
}
