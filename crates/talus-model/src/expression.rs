//! The expressions of OpenSim's `ExpressionBasedCoordinateForce`: Lepton's grammar (the
//! parser OpenSim vendors, `Vendors/lepton/src/Parser.cpp`), in the variables `q` and `qdot`.
//!
//! * numbers as C's `strtod` reads them (`1`, `.5`, `2.5e-3`);
//! * binary `+ -` (precedence 0), `* /` (1), `^` (3, right-associative, `pow`), all others
//!   left-associative; unary `-` binds tighter than `* /` and looser than `^` (`-q^2` is
//!   `-(q^2)`); parentheses;
//! * functions `sqrt exp log sin cos sec csc tan cot asin acos atan atan2 sinh cosh tanh step
//!   delta square cube recip min max abs floor ceil select` (`step(x)` is 1 for `x >= 0`,
//!   else 0; `delta(x)` 1 at 0; `select(x, y, z)` is `y` where `x != 0`, else `z`).
//!
//! Not read (refused with a message): `erf`, `erfc`, custom functions and Lepton's `;`
//! subexpression definitions. OpenSim removes all white space before parsing; so does this.

/// A parsed expression.
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    /// A number.
    Num(f64),
    /// `q`.
    Q,
    /// `qdot`.
    Qdot,
    /// Unary minus.
    Neg(Box<Expr>),
    /// A binary operator (`+ - * / ^`) and its operands.
    Bin(u8, Box<Expr>, Box<Expr>),
    /// A function and its arguments.
    Call(&'static str, Vec<Expr>),
}

/// The functions read, with their argument counts.
const FUNCTIONS: [(&str, usize); 28] = [
    ("sqrt", 1),
    ("exp", 1),
    ("log", 1),
    ("sin", 1),
    ("cos", 1),
    ("sec", 1),
    ("csc", 1),
    ("tan", 1),
    ("cot", 1),
    ("asin", 1),
    ("acos", 1),
    ("atan", 1),
    ("atan2", 2),
    ("sinh", 1),
    ("cosh", 1),
    ("tanh", 1),
    ("step", 1),
    ("delta", 1),
    ("square", 1),
    ("cube", 1),
    ("recip", 1),
    ("min", 2),
    ("max", 2),
    ("abs", 1),
    ("floor", 1),
    ("ceil", 1),
    ("select", 3),
    ("pow", 2),
];

struct Parser<'s> {
    s: &'s [u8],
    pos: usize,
}

impl Parser<'_> {
    fn peek(&self) -> Option<u8> {
        self.s.get(self.pos).copied()
    }

    fn err<T>(&self, what: &str) -> Result<T, String> {
        Err(format!("{what} at character {}", self.pos + 1))
    }

    /// Lepton's `parsePrecedence`: an operand, then binary operators of at least `min`.
    fn expr(&mut self, min: u8) -> Result<Expr, String> {
        let mut lhs = self.operand()?;
        while let Some(op) = self.peek().filter(|c| b"+-*/^".contains(c)) {
            let prec = match op {
                b'+' | b'-' => 0,
                b'*' | b'/' => 1,
                _ => 3,
            };
            if prec < min {
                break;
            }
            self.pos += 1;
            let rhs = self.expr(if op == b'^' { prec } else { prec + 1 })?;
            lhs = Expr::Bin(op, Box::new(lhs), Box::new(rhs));
        }
        Ok(lhs)
    }

    fn operand(&mut self) -> Result<Expr, String> {
        match self.peek() {
            Some(b'(') => {
                self.pos += 1;
                let e = self.expr(0)?;
                self.close()?;
                Ok(e)
            }
            Some(b'-') => {
                self.pos += 1;
                Ok(Expr::Neg(Box::new(self.expr(2)?)))
            }
            Some(c) if c.is_ascii_digit() || c == b'.' => self.number(),
            Some(c) if c.is_ascii_alphabetic() || c == b'_' => self.name(),
            Some(c) => self.err(&format!("unexpected '{}'", c as char)),
            None => self.err("unexpected end"),
        }
    }

    fn close(&mut self) -> Result<(), String> {
        if self.peek() == Some(b')') {
            self.pos += 1;
            Ok(())
        } else {
            self.err("unbalanced parentheses")
        }
    }

    fn number(&mut self) -> Result<Expr, String> {
        let start = self.pos;
        while let Some(c) = self.peek() {
            let exp_sign = (c == b'+' || c == b'-')
                && matches!(self.s.get(self.pos.wrapping_sub(1)), Some(b'e' | b'E'));
            if c.is_ascii_digit() || c == b'.' || c == b'e' || c == b'E' || exp_sign {
                self.pos += 1;
            } else {
                break;
            }
        }
        let text = std::str::from_utf8(&self.s[start..self.pos]).unwrap_or_default();
        text.parse()
            .map(Expr::Num)
            .or_else(|_| self.err(&format!("'{text}' is not a number")))
    }

    fn name(&mut self) -> Result<Expr, String> {
        let start = self.pos;
        while self
            .peek()
            .is_some_and(|c| c.is_ascii_alphanumeric() || c == b'_')
        {
            self.pos += 1;
        }
        let name = std::str::from_utf8(&self.s[start..self.pos]).unwrap_or_default();
        if self.peek() != Some(b'(') {
            return match name {
                "q" => Ok(Expr::Q),
                "qdot" => Ok(Expr::Qdot),
                _ => self.err(&format!(
                    "unknown variable '{name}' (q and qdot are defined)"
                )),
            };
        }
        let Some(&(f, n)) = FUNCTIONS.iter().find(|(f, _)| *f == name) else {
            return self.err(&format!("function '{name}' is not supported"));
        };
        self.pos += 1;
        let mut args = vec![self.expr(0)?];
        while self.peek() == Some(b',') {
            self.pos += 1;
            args.push(self.expr(0)?);
        }
        self.close()?;
        if args.len() != n {
            return self.err(&format!("{f} takes {n} argument(s), got {}", args.len()));
        }
        Ok(Expr::Call(f, args))
    }
}

impl Expr {
    /// Parses `text` (white space removed first, as OpenSim does).
    ///
    /// # Errors
    /// A message naming what is wrong and where.
    pub fn parse(text: &str) -> Result<Expr, String> {
        let s: Vec<u8> = text.bytes().filter(|c| !c.is_ascii_whitespace()).collect();
        let mut p = Parser { s: &s, pos: 0 };
        let e = p.expr(0)?;
        if p.pos < s.len() {
            return p.err("unexpected text");
        }
        Ok(e)
    }

    /// The value at `q`, `qdot`.
    pub fn eval(&self, q: f64, qdot: f64) -> f64 {
        match self {
            Expr::Num(v) => *v,
            Expr::Q => q,
            Expr::Qdot => qdot,
            Expr::Neg(e) => -e.eval(q, qdot),
            Expr::Bin(op, a, b) => {
                let (a, b) = (a.eval(q, qdot), b.eval(q, qdot));
                match op {
                    b'+' => a + b,
                    b'-' => a - b,
                    b'*' => a * b,
                    b'/' => a / b,
                    _ => a.powf(b),
                }
            }
            Expr::Call(f, args) => {
                let x: Vec<f64> = args.iter().map(|a| a.eval(q, qdot)).collect();
                call(f, &x)
            }
        }
    }
}

fn call(f: &str, x: &[f64]) -> f64 {
    let a = x[0];
    match f {
        "sqrt" => a.sqrt(),
        "exp" => a.exp(),
        "log" => a.ln(),
        "sin" => a.sin(),
        "cos" => a.cos(),
        "sec" => 1.0 / a.cos(),
        "csc" => 1.0 / a.sin(),
        "tan" => a.tan(),
        "cot" => 1.0 / a.tan(),
        "asin" => a.asin(),
        "acos" => a.acos(),
        "atan" => a.atan(),
        "atan2" => a.atan2(x[1]),
        "sinh" => a.sinh(),
        "cosh" => a.cosh(),
        "tanh" => a.tanh(),
        "step" => f64::from(u8::from(a >= 0.0)),
        "delta" => f64::from(u8::from(a == 0.0)),
        "square" => a * a,
        "cube" => a * a * a,
        "recip" => 1.0 / a,
        "min" => a.min(x[1]),
        "max" => a.max(x[1]),
        "abs" => a.abs(),
        "floor" => a.floor(),
        "ceil" => a.ceil(),
        "select" => {
            if a != 0.0 {
                x[1]
            } else {
                x[2]
            }
        }
        _ => a.powf(x[1]),
    }
}

#[cfg(test)]
mod tests {
    use super::Expr;

    fn at(text: &str, q: f64, qdot: f64) -> f64 {
        Expr::parse(text)
            .unwrap_or_else(|e| panic!("{text}: {e}"))
            .eval(q, qdot)
    }

    #[test]
    fn precedence_and_associativity_are_leptons() {
        // Closed forms computed by hand.
        assert_eq!(at("1-2-3", 0.0, 0.0), -4.0);
        assert_eq!(at("2^3^2", 0.0, 0.0), 512.0);
        assert_eq!(at("-q^2", 3.0, 0.0), -9.0);
        assert_eq!(at("-2*q", 3.0, 0.0), -6.0);
        assert_eq!(at("8/4/2", 0.0, 0.0), 1.0);
        assert_eq!(at(" -10 * q - 0.5*qdot ", 0.2, 2.0), -3.0);
        assert_eq!(at("2.5e-1*q+1E1", 4.0, 0.0), 11.0);
        assert_eq!(at("step(q-1)*max(q,qdot)", 2.0, 5.0), 5.0);
        assert_eq!(at("step(q-1)*max(q,qdot)", 0.5, 5.0), 0.0);
        assert_eq!(at("select(delta(q),1,2)", 0.0, 0.0), 1.0);
        assert_eq!(at("square(q)+cube(q)+recip(q)", 2.0, 0.0), 12.5);
    }

    #[test]
    fn malformed_expressions_are_refused() {
        for bad in ["", "q+", "(q", "x*q", "erf(q)", "min(q)", "2q", "q;a=1"] {
            assert!(Expr::parse(bad).is_err(), "{bad}");
        }
    }
}
