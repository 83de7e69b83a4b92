//! Arithmetic expressions over named parameters, as written in model files.
//!
//! Grammar (usual precedence, `^` right-associative):
//! `expr := term (('+'|'-') term)*`, `term := power (('*'|'/') power)*`,
//! `power := unary ('^' power)?`, `unary := '-' unary | atom`,
//! `atom := number | name | name '(' expr ')' | '(' expr ')'`.
//! Functions: `sqrt`, `abs`, `exp`, `ln`, `log10`, `sin`, `cos`, `tan`. Constant: `pi`.

use std::fmt;

/// A parsed expression. Names are kept as written; [`Expr::resolve`] turns them into indices.
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    /// A literal number.
    Number(f64),
    /// A parameter by name.
    Name(String),
    /// A parameter by index into a value table.
    Index(usize),
    /// Negation.
    Neg(Box<Expr>),
    /// A binary operation.
    Binary(Op, Box<Expr>, Box<Expr>),
    /// A function call.
    Call(Func, Box<Expr>),
}

/// Binary operators.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
    /// `^`
    Pow,
}

/// Built-in functions of one argument.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Func {
    /// Square root.
    Sqrt,
    /// Absolute value.
    Abs,
    /// eˣ.
    Exp,
    /// Natural logarithm.
    Ln,
    /// Base-10 logarithm.
    Log10,
    /// Sine (argument in rad).
    Sin,
    /// Cosine (argument in rad).
    Cos,
    /// Tangent (argument in rad).
    Tan,
}

impl Func {
    fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "sqrt" => Func::Sqrt,
            "abs" => Func::Abs,
            "exp" => Func::Exp,
            "ln" => Func::Ln,
            "log10" => Func::Log10,
            "sin" => Func::Sin,
            "cos" => Func::Cos,
            "tan" => Func::Tan,
            _ => return None,
        })
    }

    fn apply(self, x: f64) -> f64 {
        match self {
            Func::Sqrt => x.sqrt(),
            Func::Abs => x.abs(),
            Func::Exp => x.exp(),
            Func::Ln => x.ln(),
            Func::Log10 => x.log10(),
            Func::Sin => x.sin(),
            Func::Cos => x.cos(),
            Func::Tan => x.tan(),
        }
    }
}

/// A syntax error in an expression, with the 0-based character offset where it was found.
#[derive(Debug, Clone, PartialEq)]
pub struct ExprSyntaxError {
    /// Character offset in the expression text.
    pub offset: usize,
    /// What was wrong.
    pub message: String,
}

impl fmt::Display for ExprSyntaxError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (at character {})", self.message, self.offset + 1)
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Token {
    Number(f64),
    Name(String),
    Sym(char),
}

fn tokenize(text: &str) -> Result<Vec<(usize, Token)>, ExprSyntaxError> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_digit() || (c == '.' && chars.get(i + 1).is_some_and(|d| d.is_ascii_digit())) {
            let start = i;
            while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                i += 1;
            }
            if i < chars.len() && (chars[i] == 'e' || chars[i] == 'E') {
                let mut j = i + 1;
                if j < chars.len() && (chars[j] == '+' || chars[j] == '-') {
                    j += 1;
                }
                if j < chars.len() && chars[j].is_ascii_digit() {
                    i = j;
                    while i < chars.len() && chars[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            let s: String = chars[start..i].iter().collect();
            let v = s
                .parse::<f64>()
                .map_err(|_| ExprSyntaxError { offset: start, message: format!("`{s}` is not a number") })?;
            out.push((start, Token::Number(v)));
        } else if c.is_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            out.push((start, Token::Name(chars[start..i].iter().collect())));
        } else if "+-*/^()".contains(c) {
            out.push((i, Token::Sym(c)));
            i += 1;
        } else {
            return Err(ExprSyntaxError { offset: i, message: format!("unexpected character `{c}`") });
        }
    }
    Ok(out)
}

struct Parser {
    tokens: Vec<(usize, Token)>,
    pos: usize,
    len: usize,
}

impl Parser {
    fn peek(&self) -> Option<&Token> {
        self.tokens.get(self.pos).map(|(_, t)| t)
    }
    fn offset(&self) -> usize {
        self.tokens.get(self.pos).map_or(self.len, |(o, _)| *o)
    }
    fn eat(&mut self, c: char) -> bool {
        if self.peek() == Some(&Token::Sym(c)) {
            self.pos += 1;
            true
        } else {
            false
        }
    }
    fn err<T>(&self, message: impl Into<String>) -> Result<T, ExprSyntaxError> {
        Err(ExprSyntaxError { offset: self.offset(), message: message.into() })
    }
    fn expr(&mut self) -> Result<Expr, ExprSyntaxError> {
        let mut lhs = self.term()?;
        loop {
            let op = if self.eat('+') {
                Op::Add
            } else if self.eat('-') {
                Op::Sub
            } else {
                return Ok(lhs);
            };
            lhs = Expr::Binary(op, Box::new(lhs), Box::new(self.term()?));
        }
    }
    fn term(&mut self) -> Result<Expr, ExprSyntaxError> {
        let mut lhs = self.power()?;
        loop {
            let op = if self.eat('*') {
                Op::Mul
            } else if self.eat('/') {
                Op::Div
            } else {
                return Ok(lhs);
            };
            lhs = Expr::Binary(op, Box::new(lhs), Box::new(self.power()?));
        }
    }
    fn power(&mut self) -> Result<Expr, ExprSyntaxError> {
        let base = self.unary()?;
        if self.eat('^') { Ok(Expr::Binary(Op::Pow, Box::new(base), Box::new(self.power()?))) } else { Ok(base) }
    }
    fn unary(&mut self) -> Result<Expr, ExprSyntaxError> {
        if self.eat('-') {
            return Ok(Expr::Neg(Box::new(self.unary()?)));
        }
        if self.eat('+') {
            return self.unary();
        }
        self.atom()
    }
    fn atom(&mut self) -> Result<Expr, ExprSyntaxError> {
        match self.peek().cloned() {
            Some(Token::Number(v)) => {
                self.pos += 1;
                Ok(Expr::Number(v))
            }
            Some(Token::Name(name)) => {
                self.pos += 1;
                if self.eat('(') {
                    let Some(func) = Func::from_name(&name) else {
                        return self.err(format!(
                            "unknown function `{name}`; known: sqrt, abs, exp, ln, log10, sin, cos, tan"
                        ));
                    };
                    let arg = self.expr()?;
                    if !self.eat(')') {
                        return self.err("expected `)`");
                    }
                    Ok(Expr::Call(func, Box::new(arg)))
                } else if name == "pi" {
                    Ok(Expr::Number(std::f64::consts::PI))
                } else {
                    Ok(Expr::Name(name))
                }
            }
            Some(Token::Sym('(')) => {
                self.pos += 1;
                let inner = self.expr()?;
                if !self.eat(')') {
                    return self.err("expected `)`");
                }
                Ok(inner)
            }
            Some(Token::Sym(c)) => self.err(format!("unexpected `{c}`")),
            None => self.err("unexpected end of expression"),
        }
    }
}

impl Expr {
    /// Parses `text`.
    pub fn parse(text: &str) -> Result<Expr, ExprSyntaxError> {
        let tokens = tokenize(text)?;
        let mut parser = Parser { tokens, pos: 0, len: text.chars().count() };
        let expr = parser.expr()?;
        if parser.pos < parser.tokens.len() {
            return parser.err("unexpected text after the expression");
        }
        Ok(expr)
    }

    /// Every parameter name the expression refers to, in order of appearance.
    pub fn names(&self) -> Vec<&str> {
        let mut out = Vec::new();
        self.visit_names(&mut out);
        out
    }

    fn visit_names<'a>(&'a self, out: &mut Vec<&'a str>) {
        match self {
            Expr::Name(n) => out.push(n),
            Expr::Neg(a) | Expr::Call(_, a) => a.visit_names(out),
            Expr::Binary(_, a, b) => {
                a.visit_names(out);
                b.visit_names(out);
            }
            Expr::Number(_) | Expr::Index(_) => {}
        }
    }

    /// Replaces names by indices; `lookup` returns `None` for an unknown name, which is returned
    /// as the error.
    pub fn resolve(&self, lookup: &impl Fn(&str) -> Option<usize>) -> Result<Expr, String> {
        Ok(match self {
            Expr::Name(n) => Expr::Index(lookup(n).ok_or_else(|| n.clone())?),
            Expr::Number(v) => Expr::Number(*v),
            Expr::Index(i) => Expr::Index(*i),
            Expr::Neg(a) => Expr::Neg(Box::new(a.resolve(lookup)?)),
            Expr::Call(f, a) => Expr::Call(*f, Box::new(a.resolve(lookup)?)),
            Expr::Binary(op, a, b) => Expr::Binary(*op, Box::new(a.resolve(lookup)?), Box::new(b.resolve(lookup)?)),
        })
    }

    /// Evaluates a resolved expression against `values`. Unresolved names evaluate to NaN; a
    /// division by zero gives ±inf or NaN: callers check finiteness and name the field.
    pub fn eval(&self, values: &[f64]) -> f64 {
        match self {
            Expr::Number(v) => *v,
            Expr::Index(i) => values[*i],
            Expr::Name(_) => f64::NAN,
            Expr::Neg(a) => -a.eval(values),
            Expr::Call(f, a) => f.apply(a.eval(values)),
            Expr::Binary(op, a, b) => {
                let (x, y) = (a.eval(values), b.eval(values));
                match op {
                    Op::Add => x + y,
                    Op::Sub => x - y,
                    Op::Mul => x * y,
                    Op::Div => x / y,
                    Op::Pow => x.powf(y),
                }
            }
        }
    }

    /// Calls `f` with every parameter index a resolved expression reads.
    pub fn indices(&self, f: &mut impl FnMut(usize)) {
        match self {
            Expr::Index(i) => f(*i),
            Expr::Neg(a) | Expr::Call(_, a) => a.indices(f),
            Expr::Binary(_, a, b) => {
                a.indices(f);
                b.indices(f);
            }
            Expr::Number(_) | Expr::Name(_) => {}
        }
    }

    /// Whether the expression is a single literal number.
    pub fn as_number(&self) -> Option<f64> {
        match self {
            Expr::Number(v) => Some(*v),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eval(text: &str, names: &[(&str, f64)]) -> f64 {
        let e = Expr::parse(text).unwrap();
        let r = e.resolve(&|n| names.iter().position(|(m, _)| *m == n)).unwrap();
        r.eval(&names.iter().map(|(_, v)| *v).collect::<Vec<_>>())
    }

    #[test]
    fn precedence_and_associativity() {
        assert_eq!(eval("1 + 2 * 3", &[]), 7.0);
        assert_eq!(eval("(1 + 2) * 3", &[]), 9.0);
        assert_eq!(eval("2 ^ 3 ^ 2", &[]), 512.0);
        assert_eq!(eval("-2 ^ 2", &[]), 4.0); // unary minus binds tighter, as written
        assert_eq!(eval("8 / 4 / 2", &[]), 1.0);
        assert_eq!(eval("1e4 * 3 - 2.5e-1", &[]), 29999.75);
        assert_eq!(eval("k_ext / (1 + ratio)", &[("k_ext", 1e4), ("ratio", 7.0 / 3.0)]), 1e4 / (10.0 / 3.0));
        assert!((eval("theta_deg * pi / 180", &[("theta_deg", -10.0)]) + 10f64.to_radians()).abs() < 1e-16);
        assert_eq!(eval("sqrt(16) + abs(-1)", &[]), 5.0);
    }

    #[test]
    fn errors_point_at_the_problem() {
        assert_eq!(Expr::parse("1 + ").unwrap_err().offset, 4);
        assert_eq!(Expr::parse("2 * (3").unwrap_err().offset, 6);
        assert_eq!(Expr::parse("2 $ 3").unwrap_err().offset, 2);
        assert!(Expr::parse("foo(2)").unwrap_err().message.contains("unknown function"));
        assert!(Expr::parse("1 2").is_err());
        let e = Expr::parse("a + b").unwrap();
        assert_eq!(e.resolve(&|n| (n == "a").then_some(0)).unwrap_err(), "b");
    }

    #[test]
    fn division_by_zero_is_not_finite() {
        assert!(!eval("1 / (a - a)", &[("a", 2.0)]).is_finite());
    }
}
