//! Serialising a query algebra to SPARQL text that means the same thing.
//!
//! spargebra 0.4's `Display` writes arithmetic without parentheses, so
//! `(?a - ?b) * 1000` comes out as `?a - ?b * 1000`. Local queries never go
//! through text (the store evaluates the algebra itself); for a remote
//! endpoint we first wrap every arithmetic operand that is itself an
//! arithmetic expression in a one-argument `COALESCE(...)`, which is the
//! identity on values and errors alike and prints its own parentheses.
//! `tests/store_sparql_text.rs` checks that text → algebra is exact for every
//! library query after this rewrite.

use spargebra::algebra::{AggregateExpression, Expression, GraphPattern, OrderExpression};
use spargebra::Query;

/// SPARQL text for `query` whose parse is the same algebra (up to the
/// identity COALESCE wrappers).
pub fn to_sparql_text(query: &Query) -> String {
    parenthesize(query).to_string()
}

/// The rewrite alone (for tests).
pub fn parenthesize(query: &Query) -> Query {
    match query.clone() {
        Query::Select { dataset, pattern, base_iri } => Query::Select { dataset, pattern: pat(pattern), base_iri },
        Query::Construct { template, dataset, pattern, base_iri } => Query::Construct { template, dataset, pattern: pat(pattern), base_iri },
        Query::Describe { dataset, pattern, base_iri } => Query::Describe { dataset, pattern: pat(pattern), base_iri },
        Query::Ask { dataset, pattern, base_iri } => Query::Ask { dataset, pattern: pat(pattern), base_iri },
    }
}

fn is_arith(e: &Expression) -> bool {
    matches!(e, Expression::Add(..) | Expression::Subtract(..) | Expression::Multiply(..) | Expression::Divide(..) | Expression::UnaryPlus(_) | Expression::UnaryMinus(_))
}

fn operand(e: Expression) -> Box<Expression> {
    let e = expr(e);
    Box::new(if is_arith(&e) { Expression::Coalesce(vec![e]) } else { e })
}

fn expr(e: Expression) -> Expression {
    use Expression as E;
    let b = |x: Box<E>| Box::new(expr(*x));
    match e {
        E::Add(a, c) => E::Add(operand(*a), operand(*c)),
        E::Subtract(a, c) => E::Subtract(operand(*a), operand(*c)),
        E::Multiply(a, c) => E::Multiply(operand(*a), operand(*c)),
        E::Divide(a, c) => E::Divide(operand(*a), operand(*c)),
        E::UnaryPlus(a) => E::UnaryPlus(operand(*a)),
        E::UnaryMinus(a) => E::UnaryMinus(operand(*a)),
        E::Or(a, c) => E::Or(b(a), b(c)),
        E::And(a, c) => E::And(b(a), b(c)),
        E::Equal(a, c) => E::Equal(b(a), b(c)),
        E::SameTerm(a, c) => E::SameTerm(b(a), b(c)),
        E::Greater(a, c) => E::Greater(b(a), b(c)),
        E::GreaterOrEqual(a, c) => E::GreaterOrEqual(b(a), b(c)),
        E::Less(a, c) => E::Less(b(a), b(c)),
        E::LessOrEqual(a, c) => E::LessOrEqual(b(a), b(c)),
        E::In(a, list) => E::In(b(a), list.into_iter().map(expr).collect()),
        E::Not(a) => E::Not(b(a)),
        E::Exists(p) => E::Exists(Box::new(pat(*p))),
        E::If(a, c, d) => E::If(b(a), b(c), b(d)),
        E::Coalesce(list) => E::Coalesce(list.into_iter().map(expr).collect()),
        E::FunctionCall(f, args) => E::FunctionCall(f, args.into_iter().map(expr).collect()),
        other => other,
    }
}

fn agg(a: AggregateExpression) -> AggregateExpression {
    match a {
        AggregateExpression::FunctionCall { name, expr: e, distinct } => AggregateExpression::FunctionCall { name, expr: expr(e), distinct },
        other => other,
    }
}

fn order(o: OrderExpression) -> OrderExpression {
    match o {
        OrderExpression::Asc(e) => OrderExpression::Asc(expr(e)),
        OrderExpression::Desc(e) => OrderExpression::Desc(expr(e)),
    }
}

fn pat(p: GraphPattern) -> GraphPattern {
    use GraphPattern as G;
    let b = |x: Box<G>| Box::new(pat(*x));
    match p {
        G::Join { left, right } => G::Join { left: b(left), right: b(right) },
        G::LeftJoin { left, right, expression } => G::LeftJoin { left: b(left), right: b(right), expression: expression.map(expr) },
        G::Filter { expr: e, inner } => G::Filter { expr: expr(e), inner: b(inner) },
        G::Union { left, right } => G::Union { left: b(left), right: b(right) },
        G::Graph { name, inner } => G::Graph { name, inner: b(inner) },
        G::Extend { inner, variable, expression } => G::Extend { inner: b(inner), variable, expression: expr(expression) },
        G::Minus { left, right } => G::Minus { left: b(left), right: b(right) },
        G::OrderBy { inner, expression } => G::OrderBy { inner: b(inner), expression: expression.into_iter().map(order).collect() },
        G::Project { inner, variables } => G::Project { inner: b(inner), variables },
        G::Distinct { inner } => G::Distinct { inner: b(inner) },
        G::Reduced { inner } => G::Reduced { inner: b(inner) },
        G::Slice { inner, start, length } => G::Slice { inner: b(inner), start, length },
        G::Group { inner, variables, aggregates } => G::Group { inner: b(inner), variables, aggregates: aggregates.into_iter().map(|(v, a)| (v, agg(a))).collect() },
        G::Service { name, inner, silent } => G::Service { name, inner: b(inner), silent },
        other => other,
    }
}
