//! Arithmetic expressions over named parameters, as written in model files
//! (e.g. `"k_ext / (1 + ratio)"`).
//!
//! # Syntax and precedence
//!
//! Numbers (`2`, `0.5`, `.5`, `1e-3`), parameter names (a letter or `_`, then letters, digits
//! and `_`), the constant `pi`, parentheses, the functions `sqrt`, `abs`, `exp`, `ln`, `log10`,
//! `sin`, `cos`, `tan` (one argument, in rad for the trigonometric ones) and these operators,
//! from the tightest binding to the loosest:
//!
//! | level | operators            | associativity | examples                                  |
//! |-------|----------------------|---------------|-------------------------------------------|
//! | 1     | `^`                  | right         | `2^3^2` = 2^(3^2) = 512                   |
//! | 2     | prefix `-`, `+`      | (prefix)      | `-2^2` = −(2^2) = −4; `2^-1` = 0.5        |
//! | 3     | `*`, `/`             | left          | `8/4/2` = (8/4)/2 = 1; `-2*3` = −6        |
//! | 4     | `+`, `-`             | left          | `1-2-3` = (1−2)−3 = −4                    |
//!
//! A prefix sign binds looser than `^`, as in mathematics, Python (`-2**2`) and MATLAB
//! (`-2^2`): `-x^2` is −(x²), never (−x)². An exponent may carry its own sign (`2^-3^2` =
//! 2^(−(3²))). Grammar:
//! `sum := product (('+'|'-') product)*`, `product := signed (('*'|'/') signed)*`,
//! `signed := ('-'|'+') signed | power`, `power := atom ('^' signed)?`,
//! `atom := number | name | name '(' sum ')' | '(' sum ')'`.
//!
//! # Limits
//!
//! Hostile or generated text cannot exhaust the stack or the time of a load: an expression is at
//! most [`MAX_EXPR_LEN`] characters long and nests at most [`MAX_DEPTH`] levels deep; either limit
//! is refused with an [`ExprSyntaxError`] naming the limit, the column and a fix. Neither parsing
//! nor evaluation recurses: the parser is an operator-precedence (shunting-yard) loop with
//! explicit stacks, and it emits a flat postfix program that [`Expr::eval`] runs with a value
//! stack of at most `MAX_DEPTH + 1` numbers. There is no tree, so dropping an expression is flat
//! too.

use std::fmt;

/// Longest expression accepted, in characters (Unicode scalar values, as the error column counts
/// them). Parameter expressions in practice are below 100 characters; 4096 leaves room for
/// generated ones while bounding the work a hostile file can ask for. Longer text is refused:
/// split it into several parameters that refer to each other.
pub const MAX_EXPR_LEN: usize = 4096;

/// Deepest nesting accepted. At any point of the text, the constructs still open there each
/// count one level: an unclosed `(` (a function call's included), a prefix sign whose operand is
/// being read (a run of signs counts once, or not at all if its `-` cancel, as in `--x`), and a
/// binary operator whose right operand is being read. `(((x)))` nests 3 levels; `1 + 2 * 3` nests
/// 2 (at the `3`, the `+` and the `*` wait); `1+1+…+1` nests 1 however long it is, since each `+`
/// completes the one before; and `2^2^…^2` nests one level per `^`, since `^` groups to the
/// right. Ordinary formulas stay below 10. Deeper text is refused: define an inner part as its
/// own parameter, or drop redundant parentheses. The bound also sizes the evaluation stack.
pub const MAX_DEPTH: usize = 64;

/// A parsed expression. Single numbers and single parameter references are variants of their
/// own (the common cases, evaluated without running a program); anything larger is a
/// [`Program`]. Names are kept as written until [`Expr::resolve`] turns them into indices.
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    /// A literal number.
    Number(f64),
    /// A parameter by name.
    Name(String),
    /// A parameter by index into a value table.
    Index(usize),
    /// A compound expression, compiled to postfix.
    Program(Program),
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

impl Op {
    fn from_char(c: char) -> Option<Self> {
        Some(match c {
            '+' => Op::Add,
            '-' => Op::Sub,
            '*' => Op::Mul,
            '/' => Op::Div,
            '^' => Op::Pow,
            _ => return None,
        })
    }

    /// Binding strength, as in the table of the module documentation (higher binds tighter).
    fn precedence(self) -> u8 {
        match self {
            Op::Add | Op::Sub => 1,
            Op::Mul | Op::Div => 2,
            Op::Pow => 4,
        }
    }
}

/// Precedence of a prefix sign: between `*` / `/` and `^` (see the module documentation).
const SIGN_PRECEDENCE: u8 = 3;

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
    /// sin(x)/x, 1 at x = 0 (argument in rad): curves such as a circular arc written without a
    /// division by their curvature, so that zero curvature is the straight line.
    Sinc,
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
            "sinc" => Func::Sinc,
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
            // Below 1e-4 the series 1 − x²/6 is exact in double precision (x⁴/120 < 1e-18).
            Func::Sinc if x.abs() < 1e-4 => 1.0 - x * x / 6.0,
            Func::Sinc => x.sin() / x,
        }
    }
}

/// A syntax error in an expression, with the 0-based character offset where it was found.
#[derive(Debug, Clone, PartialEq)]
pub struct ExprSyntaxError {
    /// Character offset in the expression text (0-based; the message shows the 1-based column).
    pub offset: usize,
    /// What was wrong and, where it is not obvious, how to fix it.
    pub message: String,
}

impl fmt::Display for ExprSyntaxError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (at column {})", self.message, self.offset + 1)
    }
}

/// A compound expression compiled to a flat postfix program: operands are pushed, operators
/// combine the top of the value stack. Built by [`Expr::parse`] or [`Expr::binary`]; its
/// instructions are private so that every program is well formed (it never underflows its stack
/// and needs at most `MAX_DEPTH + 1` values).
#[derive(Debug, Clone, PartialEq)]
pub struct Program {
    code: Vec<Instr>,
    /// Unresolved names, referred to by [`Instr::PushName`].
    names: Vec<String>,
    /// Most values the program holds at once.
    stack: usize,
}

/// One instruction. The top of the value stack lives in an accumulator; `*Num` and `*Load`
/// apply an operator to the accumulator and a literal or a parameter directly (the right operand
/// of most operators in practice is a single term), which saves a push and a pop.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Instr {
    PushNum(f64),
    PushLoad(usize),
    /// An unresolved name: evaluates to NaN.
    PushName(usize),
    Neg,
    Call(Func),
    Add,
    Sub,
    Mul,
    Div,
    Pow,
    AddNum(f64),
    SubNum(f64),
    MulNum(f64),
    DivNum(f64),
    PowNum(f64),
    AddLoad(usize),
    SubLoad(usize),
    MulLoad(usize),
    DivLoad(usize),
    PowLoad(usize),
}

/// One step of a postfix program before the peephole fusions of [`Emitter`].
#[derive(Debug, Clone, Copy, PartialEq)]
enum Step {
    Num(f64),
    Load(usize),
    Name(usize),
    Neg,
    Call(Func),
    Bin(Op),
}

impl Instr {
    /// The steps this instruction stands for (one, or a fused operand and operator).
    fn steps(self) -> (Step, Option<Step>) {
        use Instr::*;
        let fused = |s: Step, op: Op| (s, Some(Step::Bin(op)));
        match self {
            PushNum(v) => (Step::Num(v), None),
            PushLoad(i) => (Step::Load(i), None),
            PushName(k) => (Step::Name(k), None),
            Neg => (Step::Neg, None),
            Call(f) => (Step::Call(f), None),
            Add => (Step::Bin(Op::Add), None),
            Sub => (Step::Bin(Op::Sub), None),
            Mul => (Step::Bin(Op::Mul), None),
            Div => (Step::Bin(Op::Div), None),
            Pow => (Step::Bin(Op::Pow), None),
            AddNum(v) => fused(Step::Num(v), Op::Add),
            SubNum(v) => fused(Step::Num(v), Op::Sub),
            MulNum(v) => fused(Step::Num(v), Op::Mul),
            DivNum(v) => fused(Step::Num(v), Op::Div),
            PowNum(v) => fused(Step::Num(v), Op::Pow),
            AddLoad(i) => fused(Step::Load(i), Op::Add),
            SubLoad(i) => fused(Step::Load(i), Op::Sub),
            MulLoad(i) => fused(Step::Load(i), Op::Mul),
            DivLoad(i) => fused(Step::Load(i), Op::Div),
            PowLoad(i) => fused(Step::Load(i), Op::Pow),
        }
    }
}

/// Builds a [`Program`] from steps, fusing a single-term right operand into its operator and
/// folding the sign of a literal; tracks the stack depth the program needs.
#[derive(Default)]
struct Emitter {
    code: Vec<Instr>,
    names: Vec<String>,
    depth: usize,
    stack: usize,
}

impl Emitter {
    fn push(&mut self, step: Step) {
        use Instr::*;
        match step {
            Step::Num(v) => self.leaf(PushNum(v)),
            Step::Load(i) => self.leaf(PushLoad(i)),
            Step::Name(k) => self.leaf(PushName(k)),
            // Negation is exact in IEEE arithmetic, so folding it into a literal, or cancelling
            // two, changes no result.
            Step::Neg => match self.code.last_mut() {
                Some(PushNum(v)) => *v = -*v,
                Some(Neg) => {
                    self.code.pop();
                }
                _ => self.code.push(Neg),
            },
            Step::Call(f) => self.code.push(Call(f)),
            Step::Bin(op) => {
                self.depth -= 1;
                // If the last instruction is a push, it is the whole right operand (a compound
                // operand ends with its operator), so it can be fused.
                let fused = match (self.code.last(), op) {
                    (Some(&PushNum(v)), Op::Add) => Some(AddNum(v)),
                    (Some(&PushNum(v)), Op::Sub) => Some(SubNum(v)),
                    (Some(&PushNum(v)), Op::Mul) => Some(MulNum(v)),
                    (Some(&PushNum(v)), Op::Div) => Some(DivNum(v)),
                    (Some(&PushNum(v)), Op::Pow) => Some(PowNum(v)),
                    (Some(&PushLoad(i)), Op::Add) => Some(AddLoad(i)),
                    (Some(&PushLoad(i)), Op::Sub) => Some(SubLoad(i)),
                    (Some(&PushLoad(i)), Op::Mul) => Some(MulLoad(i)),
                    (Some(&PushLoad(i)), Op::Div) => Some(DivLoad(i)),
                    (Some(&PushLoad(i)), Op::Pow) => Some(PowLoad(i)),
                    _ => None,
                };
                match fused {
                    Some(instr) => *self.code.last_mut().expect("fused onto a push") = instr,
                    None => self.code.push(match op {
                        Op::Add => Add,
                        Op::Sub => Sub,
                        Op::Mul => Mul,
                        Op::Div => Div,
                        Op::Pow => Pow,
                    }),
                }
            }
        }
    }

    fn leaf(&mut self, instr: Instr) {
        self.code.push(instr);
        self.depth += 1;
        self.stack = self.stack.max(self.depth);
    }

    fn name(&mut self, name: String) -> Step {
        self.names.push(name);
        Step::Name(self.names.len() - 1)
    }

    /// Appends every step of `e` (whose names are re-numbered into this emitter's table).
    fn append(&mut self, e: Expr) {
        match e {
            Expr::Number(v) => self.push(Step::Num(v)),
            Expr::Index(i) => self.push(Step::Load(i)),
            Expr::Name(n) => {
                let step = self.name(n);
                self.push(step);
            }
            Expr::Program(p) => {
                let base = self.names.len();
                self.names.extend(p.names);
                for instr in p.code {
                    let (a, b) = instr.steps();
                    for step in std::iter::once(a).chain(b) {
                        self.push(match step {
                            Step::Name(k) => Step::Name(base + k),
                            s => s,
                        });
                    }
                }
            }
        }
    }

    fn finish(mut self) -> Expr {
        debug_assert_eq!(self.depth, 1, "a complete program leaves one value");
        match self.code.as_slice() {
            [Instr::PushNum(v)] => Expr::Number(*v),
            [Instr::PushLoad(i)] => Expr::Index(*i),
            [Instr::PushName(k)] => Expr::Name(std::mem::take(&mut self.names[*k])),
            _ => Expr::Program(Program { code: self.code, names: self.names, stack: self.stack }),
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Token {
    Number(f64),
    Name(String),
    Sym(char),
}

fn tokenize(chars: &[char]) -> Result<Vec<(usize, Token)>, ExprSyntaxError> {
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
            if v.is_infinite() {
                return Err(ExprSyntaxError {
                    offset: start,
                    message: format!("`{s}` is too large for a double-precision number (at most about 1.8e308)"),
                });
            }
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

/// An operator or bracket waiting on the parser's stack.
#[derive(Debug, Clone, Copy)]
enum Pending {
    /// An open `(`, of a function call if `func` is set.
    Group { func: Option<Func> },
    /// A prefix minus (a run of signs with an odd number of `-`).
    Neg,
    /// A binary operator whose right operand is being read.
    Bin(Op),
}

impl Pending {
    /// Precedence when the parser decides whether to apply it before a following operator;
    /// `None` for a bracket, which only `)` closes.
    fn precedence(self) -> Option<u8> {
        match self {
            Pending::Group { .. } => None,
            Pending::Neg => Some(SIGN_PRECEDENCE),
            Pending::Bin(op) => Some(op.precedence()),
        }
    }

    fn step(self) -> Option<Step> {
        match self {
            Pending::Group { func } => func.map(Step::Call),
            Pending::Neg => Some(Step::Neg),
            Pending::Bin(op) => Some(Step::Bin(op)),
        }
    }
}

struct Parser {
    tokens: Vec<(usize, Token)>,
    pos: usize,
    /// Length of the text in characters: the offset of "the end".
    len: usize,
    pending: Vec<Pending>,
    out: Emitter,
}

impl Parser {
    fn peek(&self) -> Option<&Token> {
        self.tokens.get(self.pos).map(|(_, t)| t)
    }

    fn offset(&self) -> usize {
        self.tokens.get(self.pos).map_or(self.len, |(o, _)| *o)
    }

    fn err<T>(&self, message: impl Into<String>) -> Result<T, ExprSyntaxError> {
        Err(ExprSyntaxError { offset: self.offset(), message: message.into() })
    }

    /// Opens a level at the current token, refusing to go deeper than [`MAX_DEPTH`].
    fn open(&mut self, p: Pending) -> Result<(), ExprSyntaxError> {
        if self.pending.len() >= MAX_DEPTH {
            return self.err(format!(
                "the expression nests deeper than the limit of {MAX_DEPTH} levels (MAX_DEPTH; parentheses, \
                 signs and operators waiting for their right operand count); define an inner part as its own \
                 parameter, or remove redundant parentheses"
            ));
        }
        self.pending.push(p);
        Ok(())
    }

    /// Reads an operand: signs, then a number, a name, or an opening bracket (after which another
    /// operand is read). Returns with a complete operand emitted, except for pending levels.
    fn operand(&mut self) -> Result<(), ExprSyntaxError> {
        loop {
            let mut negative = false;
            let mut signs = false;
            let sign_at = self.pos;
            while let Some(Token::Sym(c @ ('-' | '+'))) = self.peek() {
                negative ^= *c == '-';
                signs = true;
                self.pos += 1;
            }
            if signs && negative {
                let here = std::mem::replace(&mut self.pos, sign_at);
                self.open(Pending::Neg)?;
                self.pos = here;
            }
            match self.peek().cloned() {
                Some(Token::Number(v)) => {
                    self.pos += 1;
                    self.out.push(Step::Num(v));
                    return Ok(());
                }
                Some(Token::Name(name)) => {
                    if self.tokens.get(self.pos + 1).is_some_and(|(_, t)| *t == Token::Sym('(')) {
                        let Some(func) = Func::from_name(&name) else {
                            return self.err(format!(
                                "unknown function `{name}`; known: sqrt, abs, exp, ln, log10, sin, cos, tan, sinc"
                            ));
                        };
                        self.open(Pending::Group { func: Some(func) })?;
                        self.pos += 2;
                        continue;
                    }
                    self.pos += 1;
                    let step = if name == "pi" { Step::Num(std::f64::consts::PI) } else { self.out.name(name) };
                    self.out.push(step);
                    return Ok(());
                }
                Some(Token::Sym('(')) => {
                    self.open(Pending::Group { func: None })?;
                    self.pos += 1;
                }
                Some(Token::Sym(c)) => return self.err(format!("unexpected `{c}`; expected a number, a name or `(`")),
                None => return self.err("unexpected end of expression"),
            }
        }
    }

    /// Applies pending operators that bind at least as tightly as one of precedence `prec`
    /// (strictly tighter if it groups to the right).
    fn reduce(&mut self, prec: u8, right_assoc: bool) {
        while let Some(&top) = self.pending.last() {
            let Some(p) = top.precedence() else { break };
            if p < prec || (p == prec && right_assoc) {
                break;
            }
            self.pending.pop();
            if let Some(step) = top.step() {
                self.out.push(step);
            }
        }
    }

    fn parse(&mut self) -> Result<(), ExprSyntaxError> {
        loop {
            self.operand()?;
            // After an operand: closing brackets, then an operator or the end.
            loop {
                match self.peek() {
                    None => {
                        self.reduce(0, false);
                        return match self.pending.last() {
                            Some(Pending::Group { .. }) => self.err("expected `)`"),
                            _ => Ok(()),
                        };
                    }
                    Some(Token::Sym(')')) => {
                        self.reduce(0, false);
                        match self.pending.pop() {
                            Some(group @ Pending::Group { .. }) => {
                                if let Some(step) = group.step() {
                                    self.out.push(step);
                                }
                                self.pos += 1;
                            }
                            _ => return self.err("unmatched `)`"),
                        }
                    }
                    Some(&Token::Sym(c)) if Op::from_char(c).is_some() => {
                        let op = Op::from_char(c).expect("checked");
                        self.reduce(op.precedence(), op == Op::Pow);
                        self.open(Pending::Bin(op))?;
                        self.pos += 1;
                        break;
                    }
                    Some(_) => {
                        return self.err("unexpected text after a complete expression; expected an operator or `)`");
                    }
                }
            }
        }
    }
}

impl Expr {
    /// Parses `text` (see the module documentation for the syntax and the limits).
    pub fn parse(text: &str) -> Result<Expr, ExprSyntaxError> {
        // Counting stops at the limit, so a huge text costs no more than one at the limit.
        if text.len() > MAX_EXPR_LEN && text.chars().nth(MAX_EXPR_LEN).is_some() {
            return Err(ExprSyntaxError {
                offset: MAX_EXPR_LEN,
                message: format!(
                    "the expression is longer than the limit of {MAX_EXPR_LEN} characters (MAX_EXPR_LEN); split \
                     it into several parameters that refer to each other"
                ),
            });
        }
        let chars: Vec<char> = text.chars().collect();
        let tokens = tokenize(&chars)?;
        let mut parser = Parser { tokens, pos: 0, len: chars.len(), pending: Vec::new(), out: Emitter::default() };
        parser.parse()?;
        Ok(parser.out.finish())
    }

    /// `a op b`, e.g. `Expr::binary(Op::Mul, Expr::Number(1e7), Expr::Index(e))` for 1e7·E. The
    /// caller keeps the nesting bounded: each call on a compound right operand adds one level.
    pub fn binary(op: Op, a: Expr, b: Expr) -> Expr {
        let mut out = Emitter::default();
        out.append(a);
        out.append(b);
        out.push(Step::Bin(op));
        out.finish()
    }

    /// Every parameter name the expression refers to, in order of appearance.
    pub fn names(&self) -> Vec<&str> {
        match self {
            Expr::Name(n) => vec![n],
            Expr::Program(p) => p
                .code
                .iter()
                .filter_map(|i| match i {
                    Instr::PushName(k) => Some(p.names[*k].as_str()),
                    _ => None,
                })
                .collect(),
            Expr::Number(_) | Expr::Index(_) => Vec::new(),
        }
    }

    /// Replaces names by indices; `lookup` returns `None` for an unknown name, which is returned
    /// as the error.
    pub fn resolve(&self, lookup: &impl Fn(&str) -> Option<usize>) -> Result<Expr, String> {
        match self {
            Expr::Name(n) => Ok(Expr::Index(lookup(n).ok_or_else(|| n.clone())?)),
            Expr::Number(_) | Expr::Index(_) => Ok(self.clone()),
            Expr::Program(p) => {
                // Rebuilt through the emitter so that a resolved name fuses like a parameter.
                let mut out = Emitter::default();
                for &instr in &p.code {
                    let (a, b) = instr.steps();
                    for step in std::iter::once(a).chain(b) {
                        out.push(match step {
                            Step::Name(k) => Step::Load(lookup(&p.names[k]).ok_or_else(|| p.names[k].clone())?),
                            s => s,
                        });
                    }
                }
                Ok(out.finish())
            }
        }
    }

    /// Evaluates a resolved expression against `values`. Unresolved names evaluate to NaN; a
    /// division by zero gives ±inf or NaN: callers check finiteness and name the field.
    pub fn eval(&self, values: &[f64]) -> f64 {
        match self {
            Expr::Number(v) => *v,
            Expr::Index(i) => values[*i],
            Expr::Name(_) => f64::NAN,
            // A small stack for the usual programs keeps the per-call initialization to a few
            // stores; the large one covers every program the parser accepts.
            Expr::Program(p) if p.stack <= 8 => run::<8>(&p.code, values),
            Expr::Program(p) if p.stack <= MAX_DEPTH + 1 => run::<{ MAX_DEPTH + 1 }>(&p.code, values),
            // Only `Expr::binary` nested deeper than MAX_DEPTH by a caller gets here.
            Expr::Program(p) => run_unbounded(&p.code, values, p.stack),
        }
    }

    /// Calls `f` with every parameter index a resolved expression reads.
    pub fn indices(&self, f: &mut impl FnMut(usize)) {
        match self {
            Expr::Index(i) => f(*i),
            Expr::Program(p) => {
                for instr in &p.code {
                    if let (Step::Load(i), _) = instr.steps() {
                        f(i);
                    }
                }
            }
            Expr::Number(_) | Expr::Name(_) => {}
        }
    }

    /// Whether the expression is a single literal number (a signed literal such as `-2` counts).
    pub fn as_number(&self) -> Option<f64> {
        match self {
            Expr::Number(v) => Some(*v),
            _ => None,
        }
    }
}

/// Runs a program with a value stack of `N` slots (`N` at least the program's `stack`). The top
/// of the stack is kept in `acc`; `stack[..sp]` holds the values below it (slot 0 receives the
/// meaningless initial `acc` at the first push, hence `stack` slots rather than `stack - 1`).
fn run<const N: usize>(code: &[Instr], values: &[f64]) -> f64 {
    let mut stack = [0.0f64; N];
    run_on(code, values, &mut stack)
}

fn run_unbounded(code: &[Instr], values: &[f64], size: usize) -> f64 {
    run_on(code, values, &mut vec![0.0; size])
}

#[inline(always)]
fn run_on(code: &[Instr], values: &[f64], stack: &mut [f64]) -> f64 {
    use Instr::*;
    let mut acc = 0.0f64;
    let mut sp = 0usize;
    for &instr in code {
        match instr {
            PushNum(v) => {
                stack[sp] = acc;
                sp += 1;
                acc = v;
            }
            PushLoad(i) => {
                stack[sp] = acc;
                sp += 1;
                acc = values[i];
            }
            PushName(_) => {
                stack[sp] = acc;
                sp += 1;
                acc = f64::NAN;
            }
            Neg => acc = -acc,
            Call(f) => acc = f.apply(acc),
            Add => {
                sp -= 1;
                acc += stack[sp]; // IEEE addition commutes exactly
            }
            Sub => {
                sp -= 1;
                acc = stack[sp] - acc;
            }
            Mul => {
                sp -= 1;
                acc *= stack[sp]; // as does multiplication
            }
            Div => {
                sp -= 1;
                acc = stack[sp] / acc;
            }
            Pow => {
                sp -= 1;
                acc = stack[sp].powf(acc);
            }
            AddNum(v) => acc += v,
            SubNum(v) => acc -= v,
            MulNum(v) => acc *= v,
            DivNum(v) => acc /= v,
            PowNum(v) => acc = acc.powf(v),
            AddLoad(i) => acc += values[i],
            SubLoad(i) => acc -= values[i],
            MulLoad(i) => acc *= values[i],
            DivLoad(i) => acc /= values[i],
            PowLoad(i) => acc = acc.powf(values[i]),
        }
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eval(text: &str, names: &[(&str, f64)]) -> f64 {
        let e = Expr::parse(text).unwrap_or_else(|e| panic!("{text}: {e}"));
        let r = e.resolve(&|n| names.iter().position(|(m, _)| *m == n)).unwrap();
        r.eval(&names.iter().map(|(_, v)| *v).collect::<Vec<_>>())
    }

    fn err(text: &str) -> ExprSyntaxError {
        Expr::parse(text).expect_err(text)
    }

    // Exact comparisons below: every case is either exactly representable or computed by the
    // same IEEE operations in the same order on both sides.
    #[test]
    fn sinc_is_continuous_through_zero() {
        assert_eq!(eval("sinc(0)", &[]), 1.0);
        // Either side of the series' switch at 1e-4 agrees with sin(x)/x to rounding.
        for x in [0.5e-4, 0.99e-4, 1e-4, 2e-4, 0.3, -2.0, 10.0_f64] {
            let got = eval("sinc(x)", &[("x", x)]);
            assert!((got - x.sin() / x).abs() <= 2.0 * f64::EPSILON, "sinc({x}) = {got}");
        }
    }

    #[test]
    fn precedence_and_associativity() {
        assert_eq!(eval("1 + 2 * 3", &[]), 7.0);
        assert_eq!(eval("(1 + 2) * 3", &[]), 9.0);
        assert_eq!(eval("2 ^ 3 ^ 2", &[]), 512.0);
        assert_eq!(eval("(2 ^ 3) ^ 2", &[]), 64.0);
        assert_eq!(eval("8 / 4 / 2", &[]), 1.0);
        assert_eq!(eval("1 - 2 - 3", &[]), -4.0);
        assert_eq!(eval("2 * 3 ^ 2", &[]), 18.0);
        assert_eq!(eval("2 ^ 3 * 2", &[]), 16.0);
        assert_eq!(eval("12 / 2 ^ 2", &[]), 3.0);
        assert_eq!(eval("1e4 * 3 - 2.5e-1", &[]), 29999.75);
        assert_eq!(eval("k_ext / (1 + ratio)", &[("k_ext", 1e4), ("ratio", 7.0 / 3.0)]), 1e4 / (1.0 + 7.0 / 3.0));
        // 1 ulp of 10° in rad is 3e-17; the product and quotient round twice.
        assert!((eval("theta_deg * pi / 180", &[("theta_deg", -10.0)]) + 10f64.to_radians()).abs() < 1e-16);
        assert_eq!(eval("sqrt(16) + abs(-1)", &[]), 5.0);
        assert_eq!(eval("sqrt(16) ^ 2", &[]), 16.0);
    }

    #[test]
    fn a_sign_binds_looser_than_power_and_tighter_than_product() {
        assert_eq!(eval("-2 ^ 2", &[]), -4.0);
        assert_eq!(eval("-2^2", &[]), -4.0);
        assert_eq!(eval("(-2) ^ 2", &[]), 4.0);
        assert_eq!(eval("-x^2", &[("x", 3.0)]), -9.0);
        assert_eq!(eval("2 ^ -1", &[]), 0.5);
        assert_eq!(eval("2 ^ -3 ^ 2", &[]), 2f64.powf(-9.0));
        assert_eq!(eval("2 ^ -1 * 4", &[]), 2.0); // (2^-1)*4, not 2^(-1*4)
        assert_eq!(eval("-2 * 3", &[]), -6.0);
        assert_eq!(eval("-2 + 3", &[]), 1.0); // (-2)+3, not -(2+3)
        assert_eq!(eval("1 - -1", &[]), 2.0);
        assert_eq!(eval("2 * -3", &[]), -6.0);
        assert_eq!(eval("--2^2", &[]), 4.0);
        assert_eq!(eval("+-+2", &[]), -2.0);
        assert_eq!(eval("-(-(x))", &[("x", 5.0)]), 5.0);
        assert_eq!(eval("-sqrt(4)", &[]), -2.0);
        assert_eq!(Expr::parse("-2").unwrap().as_number(), Some(-2.0));
    }

    #[test]
    fn errors_point_at_the_problem() {
        assert_eq!(err("1 + ").offset, 4);
        assert_eq!(err("2 * (3").offset, 6);
        assert_eq!(err("2 $ 3").offset, 2);
        assert!(err("foo(2)").message.contains("unknown function"));
        assert_eq!(err("1 2").offset, 2);
        assert_eq!(err("(1))").offset, 3);
        assert_eq!(err("()").offset, 1);
        assert_eq!(err("2 * * 3").offset, 4);
        assert_eq!(err("sqrt(1").offset, 6);
        assert_eq!(err("").offset, 0);
        assert!(err("1e999").message.contains("too large"));
        assert!(err("1.2.3").message.contains("not a number"));
        assert_eq!(err("(1").to_string(), "expected `)` (at column 3)");
        let e = Expr::parse("a + b").unwrap();
        assert_eq!(e.resolve(&|n| (n == "a").then_some(0)).unwrap_err(), "b");
    }

    #[test]
    fn division_by_zero_is_not_finite() {
        assert!(!eval("1 / (a - a)", &[("a", 2.0)]).is_finite());
    }

    #[test]
    fn names_indices_and_unresolved_names() {
        let e = Expr::parse("b * (a + b) - sqrt(c)").unwrap();
        assert_eq!(e.names(), ["b", "a", "b", "c"]);
        assert!(e.eval(&[]).is_nan());
        let r = e.resolve(&|n| ["a", "b", "c"].iter().position(|m| *m == n)).unwrap();
        let mut seen = Vec::new();
        r.indices(&mut |i| seen.push(i));
        assert_eq!(seen, [1, 0, 1, 2]);
        assert_eq!(r.eval(&[1.0, 2.0, 9.0]), 3.0);
        assert_eq!(Expr::parse("k").unwrap(), Expr::Name("k".into()));
        assert_eq!(Expr::parse("k").unwrap().resolve(&|_| Some(3)).unwrap(), Expr::Index(3));
        assert_eq!(Expr::parse("pi").unwrap(), Expr::Number(std::f64::consts::PI));
    }

    #[test]
    fn binary_builds_the_same_program_as_the_parser() {
        let e = Expr::binary(Op::Mul, Expr::Number(1e7), Expr::Index(0));
        assert_eq!(e.eval(&[2.0]), 2e7);
        assert_eq!(e, Expr::parse("1e7 * E").unwrap().resolve(&|_| Some(0)).unwrap());
        let a = Expr::parse("x - y").unwrap();
        let b = Expr::parse("y ^ 2").unwrap();
        let e = Expr::binary(Op::Div, a, b).resolve(&|n| Some(usize::from(n == "y"))).unwrap();
        assert_eq!(e.eval(&[10.0, 2.0]), 2.0);
        assert_eq!(e, Expr::parse("(x - y) / y ^ 2").unwrap().resolve(&|n| Some(usize::from(n == "y"))).unwrap());
    }

    #[test]
    fn deep_programs_built_by_hand_still_evaluate() {
        // 1 + (1 + (… + 1)): each call nests its right operand one level deeper than the parser
        // allows, which `eval` handles with a heap stack.
        let mut e = Expr::Number(1.0);
        for _ in 0..1000 {
            e = Expr::binary(Op::Add, Expr::Number(1.0), Expr::binary(Op::Mul, Expr::Number(1.0), e));
        }
        assert_eq!(e.eval(&[]), 1001.0);
    }

    #[test]
    fn the_length_limit_is_enforced_at_exactly_max_expr_len() {
        // "1+1+…+1" is 2n−1 characters for n terms; pad with spaces to the exact length.
        let n = MAX_EXPR_LEN / 2;
        let mut text = vec!["1"; n].join("+");
        text.push_str(&" ".repeat(MAX_EXPR_LEN - text.len()));
        assert_eq!(text.chars().count(), MAX_EXPR_LEN);
        assert_eq!(eval(&text, &[]), n as f64);
        text.push(' ');
        let e = err(&text);
        assert_eq!(e.offset, MAX_EXPR_LEN);
        let shown = e.to_string();
        assert!(shown.contains("4096 characters") && shown.contains("MAX_EXPR_LEN"), "{shown}");
        assert!(shown.contains("split it") && shown.contains("column 4097"), "{shown}");
        // Multi-byte characters count once each.
        let wide = format!("{}1", "\u{3000}".repeat(MAX_EXPR_LEN - 1)); // ideographic spaces
        assert_eq!(eval(&wide, &[]), 1.0);
        assert_eq!(err(&format!("\u{3000}{wide}")).offset, MAX_EXPR_LEN);
    }

    fn depth_error(text: &str, column: usize) {
        let e = err(text);
        let shown = e.to_string();
        assert!(shown.contains("64 levels") && shown.contains("MAX_DEPTH"), "{shown}");
        assert!(shown.contains("own parameter") && shown.contains(&format!("column {column}")), "{shown}");
    }

    #[test]
    fn the_depth_limit_is_enforced_at_exactly_max_depth() {
        let d = MAX_DEPTH;
        let parens = |n: usize| format!("{}x{}", "(".repeat(n), ")".repeat(n));
        assert_eq!(eval(&parens(d), &[("x", 3.0)]), 3.0);
        depth_error(&parens(d + 1), d + 1);
        let calls = |n: usize| format!("{}16{}", "abs(".repeat(n), ")".repeat(n));
        assert_eq!(eval(&calls(d), &[]), 16.0);
        depth_error(&calls(d + 1), 4 * d + 1);
        // 2^2^…^2 with n carets nests n levels: 1^1^…^1 keeps the value finite.
        let powers = |n: usize| vec!["1"; n + 1].join("^");
        assert_eq!(eval(&powers(d), &[]), 1.0);
        depth_error(&powers(d + 1), 2 * (d + 1));
        // The chain of carets is also the deepest evaluation stack: all d + 1 operands wait.
        assert!(matches!(Expr::parse(&powers(d)).unwrap(), Expr::Program(p) if p.stack == d + 1));
        let chain = ["2"; 6].join("^"); // 2^(2^(2^(2^(2^2)))) = 2^65536 overflows
        assert_eq!(eval(&chain, &[]), f64::INFINITY);
        assert_eq!(eval("2^2^2^2", &[]), 65536.0);
        // A right-nested sum opens two levels per `1+(`.
        let right = |n: usize| format!("{}1{}", "1+(".repeat(n), ")".repeat(n));
        assert_eq!(eval(&right(d / 2), &[]), (d / 2 + 1) as f64);
        // Both evaluation stacks (8 and MAX_DEPTH + 1 slots) around their switch-over.
        for n in 1..20 {
            assert!(matches!(Expr::parse(&right(n)).unwrap(), Expr::Program(p) if p.stack == n + 1));
            assert_eq!(eval(&right(n), &[]), (n + 1) as f64);
        }
        depth_error(&right(d / 2 + 1), 3 * (d / 2) + 2);
        // Alternating sign and bracket: each opens one level.
        let signed = |n: usize| format!("{}1{}", "-(".repeat(n / 2), ")".repeat(n / 2));
        assert_eq!(eval(&signed(d), &[]), 1.0);
        depth_error(&signed(d + 2), d + 1);
    }

    #[test]
    fn hostile_expressions_give_an_error_or_the_value_never_a_crash() {
        // The shapes of issue #14, which overflowed the stack of the recursive parser.
        // The length is checked first, so that the work done on a huge text is bounded.
        let long = |e: ExprSyntaxError| assert_eq!(e.offset, MAX_EXPR_LEN, "{e}");
        long(err(&format!("{}1{}", "(".repeat(10_000), ")".repeat(10_000))));
        long(err(&vec!["1"; 100_000].join("+")));
        long(err(&format!("{}1", "-".repeat(100_000))));
        long(err(&vec!["2"; 100_000].join("^")));
        // The same shapes within the length limit: long flat chains and sign runs are fine.
        assert_eq!(eval(&vec!["1"; 2000].join("+"), &[]), 2000.0);
        assert_eq!(eval(&vec!["2"; 2000].join("*"), &[]), f64::INFINITY);
        assert_eq!(eval(&format!("{}1", "-".repeat(4001)), &[]), -1.0);
        assert_eq!(eval(&format!("{}1", "-".repeat(4000)), &[]), 1.0);
        depth_error(&format!("{}1{}", "(".repeat(2000), ")".repeat(2000)), MAX_DEPTH + 1);
        depth_error(&vec!["2"; 2000].join("^"), 2 * (MAX_DEPTH + 1));
        depth_error(&format!("{}1", "-(".repeat(2000)), MAX_DEPTH + 1);
        depth_error(&format!("{}1", "(-".repeat(2000)), MAX_DEPTH + 1);
        // Unbalanced and truncated brackets at depth.
        assert_eq!(err(&"(".repeat(60)).offset, 60);
        assert_eq!(err(&format!("1{}", ")".repeat(60))).offset, 1);
        assert_eq!(err(&format!("{}1", "(".repeat(60))).message, "expected `)`");
    }
}
