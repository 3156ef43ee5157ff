//! Parsers of the numeric option values, for clap's `value_parser`: every numeric option
//! takes negative numbers (`--lowpass -1`, `--time-range -0.5 1`), and a value outside its
//! range is a usage error (exit 2) that says what the option takes. Ranges that depend on the
//! data (a time range within the trial) are checked by the command.

/// A finite number (seconds, for `--time-range`).
///
/// # Errors
/// Not a number, or NaN or infinite.
pub fn finite(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{s} is not a finite number"))
    }
}

/// A low-pass cut-off in Hz: positive, or negative for no filtering (OpenSim's -1).
///
/// # Errors
/// Not a finite number, or 0 (a 0 Hz low-pass filter leaves no signal).
pub fn cutoff_hz(s: &str) -> Result<f64, String> {
    let v = finite(s)?;
    if v == 0.0 {
        Err("a cut-off of 0 Hz leaves no signal: give a positive frequency in Hz, or a negative one (e.g. -1) for no filtering".into())
    } else {
        Ok(v)
    }
}

/// A number > 0 (a noise level, a standard deviation).
///
/// # Errors
/// Not a finite number, or 0 or below.
pub fn positive(s: &str) -> Result<f64, String> {
    let v = finite(s)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{s} is not above 0: give a positive number"))
    }
}

/// Foot degrees of freedom per side: 8 or 15.
///
/// # Errors
/// Anything else.
pub fn dof(s: &str) -> Result<usize, String> {
    match s.trim() {
        "8" => Ok(8),
        "15" => Ok(15),
        _ => Err(format!(
            "{s}: the foot has 8 or 15 degrees of freedom per side"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges() {
        assert_eq!(finite("-0.5"), Ok(-0.5));
        assert!(finite("nan").is_err() && finite("inf").is_err() && finite("x").is_err());
        assert_eq!(cutoff_hz("-1"), Ok(-1.0));
        assert_eq!(cutoff_hz("6"), Ok(6.0));
        assert!(cutoff_hz("0").unwrap_err().contains("0 Hz"));
        assert!(cutoff_hz("-0").is_err());
        assert_eq!(positive("0.002"), Ok(0.002));
        assert!(positive("0").is_err() && positive("-1e-3").is_err());
        assert_eq!((dof("8"), dof("15")), (Ok(8), Ok(15)));
        assert!(dof("-8").is_err() && dof("9").is_err());
    }
}
