//! talus-optim: general-purpose numerical optimizers, reproduced from the codes OpenSim 4.6
//! runs operation by operation, so that a minimisation stops where OpenSim's does.
//!
//! What it holds:
//! * [`lbfgs`]: Simbody's `LBFGSOptimizer`, Nocedal's limited-memory BFGS for unconstrained
//!   problems;
//! * [`lbfgsb`]: Simbody's `LBFGSBOptimizer`, L-BFGS-B 2.1 for problems with bounds on the
//!   variables.
//!
//! Both take the objective as a closure `eval(x, g) -> f` that writes the gradient; `x` is a
//! plain slice of the caller's unknowns (whatever their units).
//!
//! What it does not do: know about models, trials or files (talus-tools builds the objectives,
//! e.g. the scale tool's static pose), handle constraints other than bounds on the variables,
//! or estimate gradients (the objective supplies its own).
//!
//! This crate is also the home of the quadratic and linear programming solvers that static
//! optimization and muscle strength calibration will need.

pub mod lbfgs;
pub mod lbfgsb;
mod line_search;
mod num;
