//! Replacing a variable by a constant term in the patterns of a query
//! algebra (triple patterns, property-path patterns, graph names), in
//! sub-selects and EXISTS filters too. Expressions keep the variable (the
//! `VALUES` join binds it there).

use spargebra::algebra::{Expression, GraphPattern};
use spargebra::term::{GroundTerm, NamedNodePattern, TermPattern, TriplePattern, Variable};

type Subst = [(Variable, GroundTerm)];

fn term(t: TermPattern, s: &Subst) -> TermPattern {
    if let TermPattern::Variable(v) = &t {
        if let Some((_, g)) = s.iter().find(|(x, _)| x == v) {
            return match g {
                GroundTerm::NamedNode(n) => TermPattern::NamedNode(n.clone()),
                GroundTerm::Literal(l) => TermPattern::Literal(l.clone()),
                #[allow(unreachable_patterns)]
                _ => t,
            };
        }
    }
    t
}

fn named(t: NamedNodePattern, s: &Subst) -> NamedNodePattern {
    if let NamedNodePattern::Variable(v) = &t {
        if let Some((_, GroundTerm::NamedNode(n))) = s.iter().find(|(x, _)| x == v) {
            return NamedNodePattern::NamedNode(n.clone());
        }
    }
    t
}

fn expr(e: Expression, s: &Subst) -> Expression {
    use Expression as E;
    let b = |x: Box<E>| Box::new(expr(*x, s));
    match e {
        E::Exists(p) => E::Exists(Box::new(pattern(*p, s))),
        E::Not(a) => E::Not(b(a)),
        E::Or(a, c) => E::Or(b(a), b(c)),
        E::And(a, c) => E::And(b(a), b(c)),
        E::If(a, c, d) => E::If(b(a), b(c), b(d)),
        other => other,
    }
}

/// `p` with the variables of `s` replaced in every pattern position.
pub fn pattern(p: GraphPattern, s: &Subst) -> GraphPattern {
    use GraphPattern as G;
    let b = |x: Box<G>| Box::new(pattern(*x, s));
    match p {
        G::Bgp { patterns } => G::Bgp { patterns: patterns.into_iter().map(|t| TriplePattern { subject: term(t.subject, s), predicate: named(t.predicate, s), object: term(t.object, s) }).collect() },
        G::Path { subject, path, object } => G::Path { subject: term(subject, s), path, object: term(object, s) },
        G::Join { left, right } => G::Join { left: b(left), right: b(right) },
        G::LeftJoin { left, right, expression } => G::LeftJoin { left: b(left), right: b(right), expression: expression.map(|e| expr(e, s)) },
        G::Filter { expr: e, inner } => G::Filter { expr: expr(e, s), inner: b(inner) },
        G::Union { left, right } => G::Union { left: b(left), right: b(right) },
        G::Graph { name, inner } => G::Graph { name: named(name, s), inner: b(inner) },
        G::Extend { inner, variable, expression } => G::Extend { inner: b(inner), variable, expression: expr(expression, s) },
        G::Minus { left, right } => G::Minus { left: b(left), right: b(right) },
        G::OrderBy { inner, expression } => G::OrderBy { inner: b(inner), expression },
        G::Project { inner, variables } => G::Project { inner: b(inner), variables },
        G::Distinct { inner } => G::Distinct { inner: b(inner) },
        G::Reduced { inner } => G::Reduced { inner: b(inner) },
        G::Slice { inner, start, length } => G::Slice { inner: b(inner), start, length },
        G::Group { inner, variables, aggregates } => G::Group { inner: b(inner), variables, aggregates },
        G::Service { name, inner, silent } => G::Service { name, inner: b(inner), silent },
        other => other,
    }
}
