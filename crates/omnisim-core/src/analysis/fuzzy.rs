//! A Mamdani fuzzy system as data (MODEL.md section 8): variables with triangular and
//! trapezoidal terms, rules with AND/OR and weights, min/product implication, max
//! aggregation, and centroid / bisector / mean-of-maximum defuzzification.
//!
//! Every membership function is piecewise linear, and so is the aggregated output set
//! (a max of clipped or scaled piecewise-linear functions), so the defuzzified values are
//! computed exactly from its breakpoints rather than on a sampled universe.

use serde::{Deserialize, Serialize};

use crate::model::error::{Checker, ModelError, from_json_value};

/// A membership function on the real line.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[cfg_attr(feature = "openapi", schema(as = FuzzyMembership))]
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Membership {
    /// 0 at a, 1 at b, 0 at c (a ≤ b ≤ c); a = b or b = c gives a shoulder.
    Triangle { points: [f64; 3] },
    /// 0 at a, 1 from b to c, 0 at d (a ≤ b ≤ c ≤ d).
    Trapezoid { points: [f64; 4] },
}

impl Membership {
    /// The corner points (x, μ) of the function over `universe`, left to right.
    fn vertices(&self, universe: [f64; 2]) -> Vec<(f64, f64)> {
        let (lo, hi) = (universe[0], universe[1]);
        let raw: Vec<(f64, f64)> = match *self {
            Membership::Triangle { points: [a, b, c] } => vec![(a, 0.0), (b, 1.0), (c, 0.0)],
            Membership::Trapezoid {
                points: [a, b, c, d],
            } => vec![(a, 0.0), (b, 1.0), (c, 1.0), (d, 0.0)],
        };
        // Restrict to the universe: evaluate at its ends and keep inner corners.
        let mut out = vec![(lo, self.grade(lo))];
        for (x, _) in raw {
            if x > lo && x < hi {
                // A shoulder (two corners at one x) keeps both grades.
                out.push((x, self.grade_left(x)));
                out.push((x, self.grade(x)));
            }
        }
        out.push((hi, self.grade(hi)));
        out.dedup_by(|b, a| a.0 == b.0 && a.1 == b.1);
        out
    }

    /// μ(x), right-continuous at a vertical edge (a shoulder at a = b has μ(a) = 1).
    pub fn grade(&self, x: f64) -> f64 {
        match *self {
            Membership::Triangle { points: [a, b, c] } => ramp_up(x, a, b).min(ramp_down(x, b, c)),
            Membership::Trapezoid {
                points: [a, b, c, d],
            } => ramp_up(x, a, b).min(ramp_down(x, c, d)),
        }
    }

    /// The limit of μ from the left at x (differs from `grade` only at a vertical edge).
    fn grade_left(&self, x: f64) -> f64 {
        match *self {
            Membership::Triangle { points: [a, b, c] } => {
                ramp_up_left(x, a, b).min(ramp_down_left(x, b, c))
            }
            Membership::Trapezoid {
                points: [a, b, c, d],
            } => ramp_up_left(x, a, b).min(ramp_down_left(x, c, d)),
        }
    }

    /// The middle of the set's top (where μ = 1): where the term sits in its universe.
    pub fn peak_x(&self) -> f64 {
        match *self {
            Membership::Triangle { points: [_, b, _] } => b,
            Membership::Trapezoid {
                points: [_, b, c, _],
            } => 0.5 * (b + c),
        }
    }

    fn points(&self) -> Vec<f64> {
        match *self {
            Membership::Triangle { points } => points.to_vec(),
            Membership::Trapezoid { points } => points.to_vec(),
        }
    }
}

/// 0 below a, 1 from b on, linear between; a = b is a step at a (1 at a).
fn ramp_up(x: f64, a: f64, b: f64) -> f64 {
    if x >= b {
        1.0
    } else if x < a {
        0.0
    } else {
        (x - a) / (b - a)
    }
}
fn ramp_up_left(x: f64, a: f64, b: f64) -> f64 {
    if x > b || (x == b && a < b) {
        1.0
    } else if x <= a {
        0.0
    } else {
        (x - a) / (b - a)
    }
}
/// 1 up to b, 0 beyond c, linear between; b = c is a step at c (1 at c).
fn ramp_down(x: f64, b: f64, c: f64) -> f64 {
    if x <= b {
        1.0
    } else if x >= c {
        0.0
    } else {
        (c - x) / (c - b)
    }
}
fn ramp_down_left(x: f64, b: f64, c: f64) -> f64 {
    if x <= b {
        1.0
    } else if x > c {
        0.0
    } else if x == c {
        if b < c { 0.0 } else { 1.0 }
    } else {
        (c - x) / (c - b)
    }
}

#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[cfg_attr(feature = "openapi", schema(as = FuzzyTerm))]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Term {
    pub name: String,
    pub mf: Membership,
}

#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[cfg_attr(feature = "openapi", schema(as = FuzzyVariable))]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variable {
    pub name: String,
    /// [min, max] of the variable.
    pub universe: [f64; 2],
    pub terms: Vec<Term>,
}

/// `variable is term` (or `is not term`).
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[cfg_attr(feature = "openapi", schema(as = FuzzyClause))]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Clause {
    pub variable: String,
    pub term: String,
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub not: bool,
}

#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[cfg_attr(feature = "openapi", schema(as = FuzzyConnective))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Connective {
    #[default]
    And,
    Or,
}

#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[cfg_attr(feature = "openapi", schema(as = FuzzyRule))]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rule {
    pub id: u32,
    #[serde(rename = "if")]
    pub antecedent: Vec<Clause>,
    #[serde(default)]
    pub connective: Connective,
    #[serde(rename = "then")]
    pub consequent: Vec<Clause>,
    /// Multiplies the firing strength, in [0, 1].
    #[serde(default = "one")]
    pub weight: f64,
}

fn one() -> f64 {
    1.0
}

#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[cfg_attr(feature = "openapi", schema(as = FuzzyAndMethod))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum AndMethod {
    #[default]
    Min,
    Product,
}

#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[cfg_attr(feature = "openapi", schema(as = FuzzyOrMethod))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OrMethod {
    #[default]
    Max,
    /// a + b − a b.
    Probabilistic,
}

#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[cfg_attr(feature = "openapi", schema(as = FuzzyImplication))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Implication {
    /// Clip the consequent at the firing strength.
    #[default]
    Min,
    /// Scale the consequent by the firing strength.
    Product,
}

#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[cfg_attr(feature = "openapi", schema(as = FuzzyAggregation))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Aggregation {
    #[default]
    Max,
}

#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[cfg_attr(feature = "openapi", schema(as = FuzzyDefuzzification))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Defuzzification {
    #[default]
    Centroid,
    Bisector,
    /// Mean of maximum: the middle of the set where the output is largest.
    MeanOfMaximum,
}

/// A whole Mamdani system.
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FuzzySystem {
    pub inputs: Vec<Variable>,
    pub outputs: Vec<Variable>,
    pub rules: Vec<Rule>,
    #[serde(default)]
    pub and_method: AndMethod,
    #[serde(default)]
    pub or_method: OrMethod,
    #[serde(default)]
    pub implication: Implication,
    #[serde(default)]
    pub aggregation: Aggregation,
    #[serde(default)]
    pub defuzzification: Defuzzification,
}

/// One rule's firing strength.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[cfg_attr(feature = "openapi", schema(as = RuleStrength))]
pub struct Firing {
    pub id: u32,
    pub strength: f64,
}

/// What the system concludes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Inference {
    /// Per output, in `outputs` order: the crisp value, or None when no rule fired for it.
    pub outputs: Vec<(String, Option<f64>)>,
    pub rules: Vec<Firing>,
}

fn tri(a: f64, b: f64, c: f64) -> Membership {
    Membership::Triangle { points: [a, b, c] }
}

fn low_high(name: &str) -> Variable {
    Variable {
        name: name.to_string(),
        universe: [0.0, 1.0],
        // MODEL.md 8: LOW = triangle(0, 0, 0.5), HIGH = triangle(0.5, 1, 1).
        terms: vec![
            Term {
                name: "LOW".into(),
                mf: tri(0.0, 0.0, 0.5),
            },
            Term {
                name: "HIGH".into(),
                mf: tri(0.5, 1.0, 1.0),
            },
        ],
    }
}

fn clause(variable: &str, term: &str) -> Clause {
    Clause {
        variable: variable.into(),
        term: term.into(),
        not: false,
    }
}

impl FuzzySystem {
    /// Paper B's system exactly as MODEL.md 8 states it (rules 8 and 9 are the same rule).
    pub fn paper_b() -> FuzzySystem {
        let rule = |id, antecedent: &[(&str, &str)], consequent: &[(&str, &str)]| Rule {
            id,
            antecedent: antecedent.iter().map(|(v, t)| clause(v, t)).collect(),
            connective: Connective::And,
            consequent: consequent.iter().map(|(v, t)| clause(v, t)).collect(),
            weight: 1.0,
        };
        let (p, e, m, t) = ("precision", "energy", "maneuverability", "time");
        let (d, o) = ("differential_drive", "omni_drive");
        let to_omni: &[(&str, &str)] = &[(d, "LOW"), (o, "HIGH")];
        let to_diff: &[(&str, &str)] = &[(d, "HIGH"), (o, "LOW")];
        FuzzySystem {
            inputs: vec![low_high(p), low_high(e), low_high(m), low_high(t)],
            outputs: vec![low_high(d), low_high(o)],
            rules: vec![
                rule(1, &[(p, "LOW"), (m, "HIGH")], to_omni),
                rule(2, &[(p, "HIGH"), (m, "LOW")], to_diff),
                rule(3, &[(e, "LOW"), (m, "HIGH"), (t, "LOW")], to_omni),
                rule(4, &[(e, "HIGH"), (m, "LOW"), (t, "HIGH")], to_diff),
                rule(5, &[(e, "LOW"), (t, "LOW")], to_omni),
                rule(6, &[(e, "HIGH"), (t, "HIGH")], to_diff),
                rule(7, &[(m, "HIGH")], to_omni),
                rule(8, &[(m, "LOW")], to_diff),
                rule(9, &[(m, "LOW")], to_diff),
                rule(10, &[(p, "HIGH")], &[(d, "HIGH")]),
            ],
            and_method: AndMethod::Min,
            or_method: OrMethod::Max,
            implication: Implication::Min,
            aggregation: Aggregation::Max,
            defuzzification: Defuzzification::Centroid,
        }
    }

    /// Parses and validates a user-supplied system; paths are relative to the system.
    pub fn from_json(value: &serde_json::Value) -> Result<FuzzySystem, ModelError> {
        let system: FuzzySystem = from_json_value(value)?;
        system.validate()?;
        Ok(system)
    }

    /// Checks names, universes, membership functions and the rule base.
    pub fn validate(&self) -> Result<(), ModelError> {
        let mut check = Checker::default();
        for (kind, vars) in [("inputs", &self.inputs), ("outputs", &self.outputs)] {
            if vars.is_empty() {
                check.fail(kind, format!("the system needs at least one of its {kind}"));
            }
            for (i, v) in vars.iter().enumerate() {
                let path = format!("{kind}[{i}]");
                let [lo, hi] = v.universe;
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    check.fail(
                        format!("{path}.universe"),
                        format!("must be [min, max] with min < max, got [{lo}, {hi}]"),
                    );
                }
                if self
                    .inputs
                    .iter()
                    .chain(&self.outputs)
                    .filter(|w| w.name == v.name)
                    .count()
                    > 1
                {
                    check.fail(
                        format!("{path}.name"),
                        format!("the variable name `{}` is used twice", v.name),
                    );
                }
                if v.terms.is_empty() {
                    check.fail(
                        format!("{path}.terms"),
                        "a variable needs at least one term",
                    );
                }
                for (k, t) in v.terms.iter().enumerate() {
                    let tp = format!("{path}.terms[{k}]");
                    if v.terms.iter().filter(|u| u.name == t.name).count() > 1 {
                        check.fail(
                            format!("{tp}.name"),
                            format!("the term `{}` is defined twice", t.name),
                        );
                    }
                    let pts = t.mf.points();
                    if pts.iter().any(|x| !x.is_finite()) || pts.windows(2).any(|w| w[0] > w[1]) {
                        check.fail(
                            format!("{tp}.mf.points"),
                            "must be finite and non-decreasing",
                        );
                    } else if pts.iter().any(|&x| x < lo || x > hi) {
                        check.fail(
                            format!("{tp}.mf.points"),
                            format!(
                                "{pts:?} lies outside the universe [{lo}, {hi}] of `{}`",
                                v.name
                            ),
                        );
                    }
                }
            }
        }
        if self.rules.is_empty() {
            check.fail("rules", "the rule base is empty");
        }
        for (r, rule) in self.rules.iter().enumerate() {
            let path = format!("rules[{r}]");
            if !(0.0..=1.0).contains(&rule.weight) {
                check.fail(
                    format!("{path}.weight"),
                    format!("must lie in [0, 1], got {}", rule.weight),
                );
            }
            for (side, clauses, vars) in [
                ("if", &rule.antecedent, &self.inputs),
                ("then", &rule.consequent, &self.outputs),
            ] {
                if clauses.is_empty() {
                    check.fail(format!("{path}.{side}"), "needs at least one clause");
                }
                for (c, cl) in clauses.iter().enumerate() {
                    let cp = format!("{path}.{side}[{c}]");
                    match vars.iter().find(|v| v.name == cl.variable) {
                        None => check.fail(
                            format!("{cp}.variable"),
                            format!(
                                "no {} variable is called `{}`",
                                if side == "if" { "input" } else { "output" },
                                cl.variable
                            ),
                        ),
                        Some(v) if !v.terms.iter().any(|t| t.name == cl.term) => check.fail(
                            format!("{cp}.term"),
                            format!("`{}` has no term `{}`", cl.variable, cl.term),
                        ),
                        Some(_) => {}
                    }
                }
            }
        }
        check.finish()
    }

    /// Each input's grade in each of its terms at the crisp inputs (in `inputs` order):
    /// `[(variable, [(term, μ)])]`.
    pub fn memberships(&self, inputs: &[f64]) -> Vec<(String, Vec<(String, f64)>)> {
        self.inputs
            .iter()
            .zip(inputs)
            .map(|(v, &x)| {
                let grades = v.terms.iter().map(|t| (t.name.clone(), t.mf.grade(x)));
                (v.name.clone(), grades.collect())
            })
            .collect()
    }

    /// The grade of each antecedent clause of `rule` at the crisp inputs, `not` applied:
    /// `[(variable, term, μ)]` (clauses naming no known term are left out, as in `infer`).
    pub fn clause_grades(&self, rule: &Rule, inputs: &[f64]) -> Vec<(String, String, f64)> {
        rule.antecedent
            .iter()
            .filter_map(|cl| {
                let (i, mf) = self.term(&self.inputs, &cl.variable, &cl.term)?;
                let g = mf.grade(inputs[i]);
                let g = if cl.not { 1.0 - g } else { g };
                Some((cl.variable.clone(), cl.term.clone(), g))
            })
            .collect()
    }

    /// Whether a consequent clause pushes its output variable up (its term's top lies in
    /// the upper half of the universe; `not` flips it). None for an unknown variable/term.
    pub fn pushes_up(&self, clause: &Clause) -> Option<bool> {
        let v = self.outputs.iter().find(|v| v.name == clause.variable)?;
        let t = v.terms.iter().find(|t| t.name == clause.term)?;
        let up = t.mf.peak_x() > 0.5 * (v.universe[0] + v.universe[1]);
        Some(up != clause.not)
    }

    fn term(&self, vars: &[Variable], variable: &str, term: &str) -> Option<(usize, Membership)> {
        let (i, v) = vars.iter().enumerate().find(|(_, v)| v.name == variable)?;
        v.terms.iter().find(|t| t.name == term).map(|t| (i, t.mf))
    }

    /// Checks the crisp inputs against the universes: outside is an error, not a clamp.
    pub fn check_inputs(&self, values: &[(String, f64)]) -> Result<Vec<f64>, ModelError> {
        let mut check = Checker::default();
        let mut out = Vec::with_capacity(self.inputs.len());
        for v in &self.inputs {
            match values.iter().find(|(n, _)| n == &v.name) {
                None => {
                    check.fail(v.name.clone(), "missing input");
                    out.push(f64::NAN);
                }
                Some((_, x)) => {
                    let [lo, hi] = v.universe;
                    if !x.is_finite() || *x < lo || *x > hi {
                        check.fail(v.name.clone(), format!("must lie in [{lo}, {hi}], got {x}"));
                    }
                    out.push(*x);
                }
            }
        }
        check.finish()?;
        Ok(out)
    }

    /// Mamdani inference on crisp inputs given in `inputs` order (already checked).
    pub fn infer(&self, inputs: &[f64]) -> Inference {
        let mut firings = Vec::with_capacity(self.rules.len());
        // Per output: the implied sets (membership, strength) of every rule that fired.
        let mut implied: Vec<Vec<(Membership, f64)>> = vec![Vec::new(); self.outputs.len()];
        for rule in &self.rules {
            let mut strength: Option<f64> = None;
            for cl in &rule.antecedent {
                let Some((i, mf)) = self.term(&self.inputs, &cl.variable, &cl.term) else {
                    continue;
                };
                let mut g = mf.grade(inputs[i]);
                if cl.not {
                    g = 1.0 - g;
                }
                strength = Some(match (strength, rule.connective) {
                    (None, _) => g,
                    (Some(s), Connective::And) => match self.and_method {
                        AndMethod::Min => s.min(g),
                        AndMethod::Product => s * g,
                    },
                    (Some(s), Connective::Or) => match self.or_method {
                        OrMethod::Max => s.max(g),
                        OrMethod::Probabilistic => s + g - s * g,
                    },
                });
            }
            let strength = strength.unwrap_or(0.0) * rule.weight;
            firings.push(Firing {
                id: rule.id,
                strength,
            });
            if strength > 0.0 {
                for cl in &rule.consequent {
                    if let Some((o, mf)) = self.term(&self.outputs, &cl.variable, &cl.term) {
                        implied[o].push((mf, strength));
                    }
                }
            }
        }
        let outputs = self
            .outputs
            .iter()
            .zip(&implied)
            .map(|(v, sets)| {
                let value = if sets.is_empty() {
                    None
                } else {
                    let shape = aggregate(sets, v.universe, self.implication);
                    defuzzify(&shape, self.defuzzification)
                };
                (v.name.clone(), value)
            })
            .collect();
        Inference {
            outputs,
            rules: firings,
        }
    }
}

/// The aggregated output set as a polyline (x ascending; a vertical edge is two points
/// at one x).
pub fn aggregate(
    sets: &[(Membership, f64)],
    universe: [f64; 2],
    implication: Implication,
) -> Vec<(f64, f64)> {
    // Each implied set as a polyline.
    let lines: Vec<Vec<(f64, f64)>> = sets
        .iter()
        .map(|(mf, s)| {
            let v = mf.vertices(universe);
            match implication {
                Implication::Product => v.into_iter().map(|(x, y)| (x, y * s)).collect(),
                Implication::Min => clip(&v, *s),
            }
        })
        .collect();
    // Breakpoints: every vertex, and every crossing of two polylines.
    let mut xs: Vec<f64> = lines.iter().flatten().map(|p| p.0).collect();
    for (a, la) in lines.iter().enumerate() {
        for lb in &lines[a + 1..] {
            for sa in la.windows(2) {
                for sb in lb.windows(2) {
                    if let Some(x) = crossing(sa, sb) {
                        xs.push(x);
                    }
                }
            }
        }
    }
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let mut out = Vec::with_capacity(2 * xs.len());
    for &x in &xs {
        let left = lines.iter().map(|l| eval_left(l, x)).fold(0.0, f64::max);
        let right = lines.iter().map(|l| eval_right(l, x)).fold(0.0, f64::max);
        out.push((x, left));
        if right != left {
            out.push((x, right));
        }
    }
    out
}

/// min(s, polyline), adding the points where the polyline crosses the level s.
fn clip(v: &[(f64, f64)], s: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(v.len() * 2);
    for (k, &(x, y)) in v.iter().enumerate() {
        if k > 0 {
            let (x0, y0) = v[k - 1];
            if (y0 - s) * (y - s) < 0.0 && x > x0 {
                let xc = x0 + (s - y0) / (y - y0) * (x - x0);
                out.push((xc, s));
            }
        }
        out.push((x, y.min(s)));
    }
    out
}

/// Where two segments' lines cross strictly inside both x ranges.
fn crossing(a: &[(f64, f64)], b: &[(f64, f64)]) -> Option<f64> {
    let (lo, hi) = (a[0].0.max(b[0].0), a[1].0.min(b[1].0));
    if hi <= lo || a[1].0 <= a[0].0 || b[1].0 <= b[0].0 {
        return None;
    }
    let line =
        |s: &[(f64, f64)], x: f64| s[0].1 + (s[1].1 - s[0].1) * (x - s[0].0) / (s[1].0 - s[0].0);
    let (da, db) = (line(a, lo) - line(b, lo), line(a, hi) - line(b, hi));
    if da * db < 0.0 {
        Some(lo + da / (da - db) * (hi - lo))
    } else {
        None
    }
}

/// The polyline's value approaching x from the left (the lower point of a vertical edge
/// comes first in x order).
fn eval_left(l: &[(f64, f64)], x: f64) -> f64 {
    if x < l[0].0 || x > l[l.len() - 1].0 {
        return 0.0;
    }
    for w in l.windows(2) {
        if x > w[0].0 && x <= w[1].0 {
            return w[0].1 + (w[1].1 - w[0].1) * (x - w[0].0) / (w[1].0 - w[0].0);
        }
    }
    l[0].1
}

fn eval_right(l: &[(f64, f64)], x: f64) -> f64 {
    if x < l[0].0 || x > l[l.len() - 1].0 {
        return 0.0;
    }
    for w in l.windows(2) {
        if x >= w[0].0 && x < w[1].0 {
            return w[0].1 + (w[1].1 - w[0].1) * (x - w[0].0) / (w[1].0 - w[0].0);
        }
    }
    l[l.len() - 1].1
}

/// Area and first moment of the polyline, piece by piece (exact for linear pieces).
fn pieces(shape: &[(f64, f64)]) -> impl Iterator<Item = (f64, f64, f64, f64, f64, f64)> + '_ {
    shape.windows(2).filter(|w| w[1].0 > w[0].0).map(|w| {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        let h = x1 - x0;
        let area = 0.5 * (y0 + y1) * h;
        // ∫ x y dx for y linear from y0 to y1.
        let moment = h * (x0 * (2.0 * y0 + y1) + x1 * (y0 + 2.0 * y1)) / 6.0;
        (x0, y0, x1, y1, area, moment)
    })
}

/// The crisp value of an aggregated set; None when the set is empty (zero area and no
/// maximum above 0).
pub fn defuzzify(shape: &[(f64, f64)], method: Defuzzification) -> Option<f64> {
    let total: f64 = pieces(shape).map(|p| p.4).sum();
    match method {
        Defuzzification::Centroid => {
            if total <= 0.0 {
                return None;
            }
            Some(pieces(shape).map(|p| p.5).sum::<f64>() / total)
        }
        Defuzzification::Bisector => {
            if total <= 0.0 {
                return None;
            }
            let half = 0.5 * total;
            let mut acc = 0.0;
            for (x0, y0, x1, y1, area, _) in pieces(shape) {
                if acc + area >= half && area > 0.0 {
                    // Solve ∫_{x0}^{x} y = half − acc with y linear: a quadratic in u = x − x0.
                    let need = half - acc;
                    let slope = (y1 - y0) / (x1 - x0);
                    let u = if slope.abs() < 1e-15 {
                        need / y0
                    } else {
                        (-y0 + (y0 * y0 + 2.0 * slope * need).max(0.0).sqrt()) / slope
                    };
                    return Some(x0 + u.clamp(0.0, x1 - x0));
                }
                acc += area;
            }
            shape.last().map(|p| p.0)
        }
        Defuzzification::MeanOfMaximum => {
            let peak = shape.iter().map(|p| p.1).fold(0.0, f64::max);
            if peak <= 0.0 {
                return None;
            }
            let tol = 1e-12;
            // Plateaus at the peak weigh by their length; isolated peak points count when
            // there is no plateau.
            let (mut length, mut moment) = (0.0, 0.0);
            for w in shape.windows(2) {
                if (w[0].1 - peak).abs() < tol && (w[1].1 - peak).abs() < tol && w[1].0 > w[0].0 {
                    length += w[1].0 - w[0].0;
                    moment += 0.5 * (w[0].0 + w[1].0) * (w[1].0 - w[0].0);
                }
            }
            if length > 0.0 {
                Some(moment / length)
            } else {
                let xs: Vec<f64> = shape
                    .iter()
                    .filter(|p| (p.1 - peak).abs() < tol)
                    .map(|p| p.0)
                    .collect();
                Some(xs.iter().sum::<f64>() / xs.len() as f64)
            }
        }
    }
}
