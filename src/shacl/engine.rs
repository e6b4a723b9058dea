//! Shape parsing and evaluation.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;

use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

use oxigraph::model::{Literal, NamedNode, Term};
use regex::Regex;

use super::report::{Severity, ValidationReport, ValidationResult};
use super::view::View;
use crate::store::{QueryOutcome, StoreError};
use crate::vocab;

fn sh(local: &str) -> NamedNode {
    NamedNode::new_unchecked(format!("{}{local}", vocab::SH))
}
fn iri(s: &str) -> NamedNode {
    NamedNode::new_unchecked(s)
}

#[derive(Debug, Clone)]
enum Path {
    Predicate(NamedNode),
    Inverse(Box<Path>),
    Sequence(Vec<Path>),
    Alternative(Vec<Path>),
    ZeroOrMore(Box<Path>),
    OneOrMore(Box<Path>),
    ZeroOrOne(Box<Path>),
}

impl Path {
    fn sparql(&self) -> String {
        match self {
            Path::Predicate(p) => p.to_string(),
            Path::Inverse(p) => format!("^{}", p.sparql()),
            Path::Sequence(v) => v.iter().map(Path::sparql).collect::<Vec<_>>().join("/"),
            Path::Alternative(v) => format!("({})", v.iter().map(Path::sparql).collect::<Vec<_>>().join("|")),
            Path::ZeroOrMore(p) => format!("({})*", p.sparql()),
            Path::OneOrMore(p) => format!("({})+", p.sparql()),
            Path::ZeroOrOne(p) => format!("({})?", p.sparql()),
        }
    }
}

#[derive(Debug, Clone)]
enum Target {
    Class(Term),
    Node(Term),
    SubjectsOf(NamedNode),
    ObjectsOf(NamedNode),
}

#[derive(Debug, Clone)]
enum Constraint {
    Class(Term),
    Datatype(NamedNode),
    NodeKind(NamedNode),
    MinCount(u64),
    MaxCount(u64),
    MinInclusive(Literal),
    MaxInclusive(Literal),
    MinExclusive(Literal),
    MaxExclusive(Literal),
    MinLength(u64),
    MaxLength(u64),
    Pattern(Regex, String),
    In(Vec<Term>),
    HasValue(Term),
    Node(usize),
    Property(usize),
    And(Vec<usize>),
    Or(Vec<usize>),
    Not(usize),
    Xone(Vec<usize>),
    Sparql { query: String, message: Option<String> },
}

#[derive(Debug)]
struct Shape {
    node: Term,
    path: Option<Path>,
    /// `path` in SPARQL syntax, rendered once for reports.
    path_text: Option<String>,
    targets: Vec<Target>,
    constraints: Vec<Constraint>,
    message: Option<String>,
    severity: Severity,
    deactivated: bool,
}

/// sh: terms on a shape that carry no constraint of their own.
const NON_VALIDATING: &[&str] = &["name", "description", "order", "group", "defaultValue", "message", "severity", "deactivated", "path", "targetClass", "targetNode", "targetSubjectsOf", "targetObjectsOf", "flags", "declare", "prefixes"];

struct Shapes {
    shapes: Vec<Shape>,
    index: HashMap<Term, usize>,
}

fn list_items(view: &dyn View, head: &Term) -> Result<Vec<Term>, StoreError> {
    let (first, rest, nil) = (iri(vocab::RDF_FIRST), iri(vocab::RDF_REST), Term::from(iri(vocab::RDF_NIL)));
    let mut out = Vec::new();
    let mut cur = head.clone();
    let mut seen = HashSet::default();
    while cur != nil {
        if !seen.insert(cur.clone()) {
            return Err(StoreError::Shapes(format!("RDF list {head} is cyclic")));
        }
        let f = view.objects(&cur, &first)?;
        let r = view.objects(&cur, &rest)?;
        match (f.as_slice(), r.as_slice()) {
            ([f], [r]) => {
                out.push(f.clone());
                cur = r.clone();
            }
            _ => return Err(StoreError::Shapes(format!("{head} is not a well-formed RDF list"))),
        }
    }
    Ok(out)
}

fn one_literal(values: &[Term], what: &str, shape: &Term) -> Result<Literal, StoreError> {
    match values {
        [Term::Literal(l)] => Ok(l.clone()),
        _ => Err(StoreError::Shapes(format!("shape {shape}: sh:{what} needs exactly one literal"))),
    }
}

fn one_count(values: &[Term], what: &str, shape: &Term) -> Result<u64, StoreError> {
    one_literal(values, what, shape)?.value().parse().map_err(|_| StoreError::Shapes(format!("shape {shape}: sh:{what} needs a non-negative integer")))
}

impl Shapes {
    fn parse(view: &dyn View) -> Result<Self, StoreError> {
        let mut shapes = Shapes { shapes: Vec::new(), index: HashMap::default() };
        let rdf_type = iri(vocab::RDF_TYPE);
        let mut roots: Vec<Term> = Vec::new();
        for kind in ["NodeShape", "PropertyShape"] {
            roots.extend(view.subjects(&rdf_type, &sh(kind).into())?);
        }
        for t in ["targetClass", "targetNode", "targetSubjectsOf", "targetObjectsOf"] {
            roots.extend(view.with_predicate(&sh(t))?.into_iter().map(|(s, _)| s));
        }
        roots.sort_by_key(|t| t.to_string());
        roots.dedup();
        for r in roots {
            shapes.shape(view, &r)?;
        }
        Ok(shapes)
    }

    fn shape(&mut self, view: &dyn View, node: &Term) -> Result<usize, StoreError> {
        if let Some(&i) = self.index.get(node) {
            return Ok(i);
        }
        let idx = self.shapes.len();
        self.index.insert(node.clone(), idx);
        self.shapes.push(Shape { node: node.clone(), path: None, path_text: None, targets: Vec::new(), constraints: Vec::new(), message: None, severity: Severity::Violation, deactivated: false });
        let mut grouped: Vec<(String, Vec<Term>)> = Vec::new();
        let mut other_types = Vec::new();
        for (p, o) in view.predicate_objects(node)? {
            if p.as_str() == vocab::RDF_TYPE {
                other_types.push(o);
                continue;
            }
            let Some(local) = p.as_str().strip_prefix(vocab::SH) else { continue };
            match grouped.iter_mut().find(|(k, _)| k == local) {
                Some((_, v)) => v.push(o),
                None => grouped.push((local.to_owned(), vec![o])),
            }
        }
        // Implicit class target: a shape that is also a class targets its instances.
        for t in &other_types {
            if matches!(t, Term::NamedNode(n) if n.as_str() == "http://www.w3.org/2000/01/rdf-schema#Class"
                || n.as_str() == "http://www.w3.org/2002/07/owl#Class")
            {
                self.shapes[idx].targets.push(Target::Class(node.clone()));
            }
        }
        let flags = grouped.iter().find(|(k, _)| k == "flags").map(|(_, v)| v.clone());
        for (local, values) in grouped {
            let mut constraints = Vec::new();
            match local.as_str() {
                "path" => {
                    let [p] = values.as_slice() else {
                        return Err(StoreError::Shapes(format!("shape {node} has several sh:path")));
                    };
                    let path = parse_path(view, p)?;
                    self.shapes[idx].path_text = Some(path.sparql());
                    self.shapes[idx].path = Some(path);
                }
                "message" => {
                    if let Some(Term::Literal(l)) = values.first() {
                        self.shapes[idx].message = Some(l.value().to_owned());
                    }
                }
                "severity" => {
                    self.shapes[idx].severity = match values.first() {
                        Some(Term::NamedNode(n)) if n.as_str().ends_with("#Warning") => Severity::Warning,
                        Some(Term::NamedNode(n)) if n.as_str().ends_with("#Info") => Severity::Info,
                        _ => Severity::Violation,
                    }
                }
                "deactivated" => {
                    self.shapes[idx].deactivated = matches!(values.first(), Some(Term::Literal(l)) if l.value() == "true");
                }
                "targetClass" => self.shapes[idx].targets.extend(values.into_iter().map(Target::Class)),
                "targetNode" => self.shapes[idx].targets.extend(values.into_iter().map(Target::Node)),
                "targetSubjectsOf" | "targetObjectsOf" => {
                    for v in values {
                        let Term::NamedNode(p) = v else {
                            return Err(StoreError::Shapes(format!("shape {node}: sh:{local} needs an IRI")));
                        };
                        self.shapes[idx].targets.push(if local == "targetSubjectsOf" { Target::SubjectsOf(p) } else { Target::ObjectsOf(p) });
                    }
                }
                "class" => constraints.extend(values.into_iter().map(Constraint::Class)),
                "datatype" | "nodeKind" => {
                    for v in values {
                        let Term::NamedNode(n) = v else {
                            return Err(StoreError::Shapes(format!("shape {node}: sh:{local} needs an IRI")));
                        };
                        constraints.push(if local == "datatype" { Constraint::Datatype(n) } else { Constraint::NodeKind(n) });
                    }
                }
                "minCount" => constraints.push(Constraint::MinCount(one_count(&values, &local, node)?)),
                "maxCount" => constraints.push(Constraint::MaxCount(one_count(&values, &local, node)?)),
                "minLength" => constraints.push(Constraint::MinLength(one_count(&values, &local, node)?)),
                "maxLength" => constraints.push(Constraint::MaxLength(one_count(&values, &local, node)?)),
                "minInclusive" => constraints.push(Constraint::MinInclusive(one_literal(&values, &local, node)?)),
                "maxInclusive" => constraints.push(Constraint::MaxInclusive(one_literal(&values, &local, node)?)),
                "minExclusive" => constraints.push(Constraint::MinExclusive(one_literal(&values, &local, node)?)),
                "maxExclusive" => constraints.push(Constraint::MaxExclusive(one_literal(&values, &local, node)?)),
                "pattern" => {
                    let pat = one_literal(&values, &local, node)?;
                    let f = flags.as_ref().and_then(|f| f.first()).map(|t| match t {
                        Term::Literal(l) => l.value().to_owned(),
                        _ => String::new(),
                    });
                    let src = match f {
                        Some(f) if !f.is_empty() => format!("(?{f}){}", pat.value()),
                        _ => pat.value().to_owned(),
                    };
                    let re = Regex::new(&src).map_err(|e| StoreError::Shapes(format!("shape {node}: sh:pattern does not compile: {e}")))?;
                    constraints.push(Constraint::Pattern(re, pat.value().to_owned()));
                }
                "in" => {
                    for v in values {
                        constraints.push(Constraint::In(list_items(view, &v)?));
                    }
                }
                "hasValue" => constraints.extend(values.into_iter().map(Constraint::HasValue)),
                "node" | "property" | "not" => {
                    for v in values {
                        let i = self.shape(view, &v)?;
                        constraints.push(match local.as_str() {
                            "node" => Constraint::Node(i),
                            "property" => Constraint::Property(i),
                            _ => Constraint::Not(i),
                        });
                    }
                }
                "and" | "or" | "xone" => {
                    for v in values {
                        let mut members = Vec::new();
                        for m in list_items(view, &v)? {
                            members.push(self.shape(view, &m)?);
                        }
                        constraints.push(match local.as_str() {
                            "and" => Constraint::And(members),
                            "or" => Constraint::Or(members),
                            _ => Constraint::Xone(members),
                        });
                    }
                }
                "sparql" => {
                    for v in values {
                        constraints.push(parse_sparql_constraint(view, &v)?);
                    }
                }
                other if NON_VALIDATING.contains(&other) => {}
                other => {
                    return Err(StoreError::Shapes(format!(
                        "shape {node} uses sh:{other}, which metrograph's SHACL engine does not implement; \
                         it refuses to skip a constraint silently"
                    )))
                }
            }
            self.shapes[idx].constraints.extend(constraints);
        }
        Ok(idx)
    }
}

fn parse_path(view: &dyn View, p: &Term) -> Result<Path, StoreError> {
    match p {
        Term::NamedNode(n) => Ok(Path::Predicate(n.clone())),
        Term::BlankNode(_) => {
            let first = view.objects(p, &iri(vocab::RDF_FIRST))?;
            if !first.is_empty() {
                let items = list_items(view, p)?;
                return Ok(Path::Sequence(items.iter().map(|i| parse_path(view, i)).collect::<Result<_, _>>()?));
            }
            for (name, make) in [("inversePath", Path::Inverse as fn(Box<Path>) -> Path), ("zeroOrMorePath", Path::ZeroOrMore), ("oneOrMorePath", Path::OneOrMore), ("zeroOrOnePath", Path::ZeroOrOne)] {
                if let [inner] = view.objects(p, &sh(name))?.as_slice() {
                    return Ok(make(Box::new(parse_path(view, inner)?)));
                }
            }
            if let [list] = view.objects(p, &sh("alternativePath"))?.as_slice() {
                let items = list_items(view, list)?;
                return Ok(Path::Alternative(items.iter().map(|i| parse_path(view, i)).collect::<Result<_, _>>()?));
            }
            Err(StoreError::Shapes(format!("unsupported or malformed sh:path {p}")))
        }
        _ => Err(StoreError::Shapes(format!("sh:path {p} is a literal"))),
    }
}

fn parse_sparql_constraint(view: &dyn View, node: &Term) -> Result<Constraint, StoreError> {
    let select = match view.objects(node, &sh("select"))?.as_slice() {
        [Term::Literal(l)] => l.value().to_owned(),
        _ => return Err(StoreError::Shapes(format!("SPARQL constraint {node} needs exactly one sh:select"))),
    };
    let message = match view.objects(node, &sh("message"))?.first() {
        Some(Term::Literal(l)) => Some(l.value().to_owned()),
        _ => None,
    };
    let mut prologue = String::new();
    for holder in view.objects(node, &sh("prefixes"))? {
        for decl in view.objects(&holder, &sh("declare"))? {
            let prefix = view.objects(&decl, &sh("prefix"))?;
            let ns = view.objects(&decl, &sh("namespace"))?;
            if let (Some(Term::Literal(p)), Some(Term::Literal(n))) = (prefix.first(), ns.first()) {
                prologue.push_str(&format!("PREFIX {}: <{}>\n", p.value(), n.value()));
            }
        }
    }
    Ok(Constraint::Sparql { query: format!("{prologue}{select}"), message })
}

/// A SPARQL constraint's selected `?value`s, by `$this` (a `$this` with
/// no `?value` column selects `None`).
type ValuesByThis = HashMap<Term, Vec<Option<Term>>>;

struct Ctx<'a> {
    view: &'a dyn View,
    shapes: &'a Shapes,
    superclasses: RefCell<HashMap<Term, Rc<HashSet<Term>>>>,
    /// Per SPARQL constraint (by query text): the `?value`s selected for each `$this`.
    sparql_results: RefCell<HashMap<String, Rc<ValuesByThis>>>,
}

impl Ctx<'_> {
    fn super_closure(&self, class: &Term) -> Result<Rc<HashSet<Term>>, StoreError> {
        if let Some(s) = self.superclasses.borrow().get(class) {
            return Ok(Rc::clone(s));
        }
        let sub = iri(vocab::RDFS_SUBCLASS_OF);
        let mut seen = HashSet::default();
        seen.insert(class.clone());
        let mut queue = VecDeque::from([class.clone()]);
        while let Some(c) = queue.pop_front() {
            for s in self.view.objects(&c, &sub)? {
                if seen.insert(s.clone()) {
                    queue.push_back(s);
                }
            }
        }
        let seen = Rc::new(seen);
        self.superclasses.borrow_mut().insert(class.clone(), Rc::clone(&seen));
        Ok(seen)
    }

    fn is_instance(&self, node: &Term, class: &Term) -> Result<bool, StoreError> {
        for t in self.view.objects(node, &iri(vocab::RDF_TYPE))? {
            if self.super_closure(&t)?.contains(class) {
                return Ok(true);
            }
        }
        Ok(false)
    }

    fn instances(&self, class: &Term) -> Result<Vec<Term>, StoreError> {
        let sub = iri(vocab::RDFS_SUBCLASS_OF);
        let mut classes = HashSet::default();
        classes.insert(class.clone());
        let mut queue = VecDeque::from([class.clone()]);
        while let Some(c) = queue.pop_front() {
            for s in self.view.subjects(&sub, &c)? {
                if classes.insert(s.clone()) {
                    queue.push_back(s);
                }
            }
        }
        let mut out = Vec::new();
        for c in classes {
            out.extend(self.view.subjects(&iri(vocab::RDF_TYPE), &c)?);
        }
        Ok(out)
    }

    fn eval_path(&self, path: &Path, focus: &Term) -> Result<Vec<Term>, StoreError> {
        let mut out = match path {
            Path::Predicate(p) => self.view.objects(focus, p)?,
            Path::Inverse(inner) => match inner.as_ref() {
                Path::Predicate(p) => self.view.subjects(p, focus)?,
                _ => return Err(StoreError::Shapes("only inverses of predicates are supported".into())),
            },
            Path::Sequence(steps) => {
                let mut cur = vec![focus.clone()];
                for s in steps {
                    let mut next = Vec::new();
                    for n in &cur {
                        next.extend(self.eval_path(s, n)?);
                    }
                    cur = next;
                }
                cur
            }
            Path::Alternative(alts) => {
                let mut v = Vec::new();
                for a in alts {
                    v.extend(self.eval_path(a, focus)?);
                }
                v
            }
            Path::ZeroOrOne(inner) => {
                let mut v = vec![focus.clone()];
                v.extend(self.eval_path(inner, focus)?);
                v
            }
            Path::ZeroOrMore(inner) | Path::OneOrMore(inner) => {
                let mut seen = HashSet::default();
                if matches!(path, Path::ZeroOrMore(_)) {
                    seen.insert(focus.clone());
                }
                let mut queue = VecDeque::from([focus.clone()]);
                while let Some(n) = queue.pop_front() {
                    for m in self.eval_path(inner, &n)? {
                        if seen.insert(m.clone()) {
                            queue.push_back(m);
                        }
                    }
                }
                seen.into_iter().collect()
            }
        };
        if !matches!(path, Path::Predicate(_) | Path::Inverse(_)) && out.len() > 1 {
            let mut seen = HashSet::with_capacity_and_hasher(out.len(), Default::default());
            out.retain(|t| seen.insert(t.clone()));
        }
        Ok(out)
    }

    /// Runs a SPARQL constraint once with `$this` free (instead of once per
    /// focus node with `$this` pre-bound) and indexes its solutions by `$this`.
    /// Equivalent for constraints whose `$this` occurs in the top-level
    /// pattern, as SHACL's pre-binding requires in practice; ours do.
    fn sparql_selected(&self, query: &str) -> Result<Rc<ValuesByThis>, StoreError> {
        if let Some(r) = self.sparql_results.borrow().get(query) {
            return Ok(Rc::clone(r));
        }
        let mut by_this: ValuesByThis = HashMap::default();
        if let QueryOutcome::Solutions { variables, rows } = self.view.select_all(query)? {
            let this_idx = variables.iter().position(|x| x.as_str() == "this");
            let value_idx = variables.iter().position(|x| x.as_str() == "value");
            let Some(this_idx) = this_idx else {
                return Err(StoreError::Shapes(format!("SPARQL constraint must select $this: {query}")));
            };
            for row in rows {
                if let Some(this) = row[this_idx].clone() {
                    by_this.entry(this).or_default().push(value_idx.and_then(|i| row[i].clone()));
                }
            }
        }
        let r = Rc::new(by_this);
        self.sparql_results.borrow_mut().insert(query.to_owned(), Rc::clone(&r));
        Ok(r)
    }

    fn conforms(&self, shape: usize, node: &Term) -> Result<bool, StoreError> {
        let mut sink = Vec::new();
        self.check(shape, node, &mut sink)?;
        Ok(sink.is_empty())
    }

    /// Validates `focus` against shape `idx`, pushing results to `out`.
    fn check(&self, idx: usize, focus: &Term, out: &mut Vec<ValidationResult>) -> Result<(), StoreError> {
        let shape = &self.shapes.shapes[idx];
        if shape.deactivated {
            return Ok(());
        }
        let values = match &shape.path {
            Some(p) => self.eval_path(p, focus)?,
            None => vec![focus.clone()],
        };
        let path_text = &shape.path_text;
        let mk = |component: &str, value: Option<&Term>, detail: String, message: Option<&str>| ValidationResult {
            focus: focus.to_string(),
            path: path_text.clone(),
            value: value.map(Term::to_string),
            component: format!("sh:{component}ConstraintComponent"),
            shape: shape.node.to_string(),
            message: message.or(shape.message.as_deref()).unwrap_or(&detail).to_owned(),
            detail,
            severity: shape.severity,
            source: None,
        };
        let mut found: Vec<ValidationResult> = Vec::new();
        macro_rules! report {
            ($($a:expr),* $(,)?) => { found.push(mk($($a),*)) };
        }
        for c in &shape.constraints {
            match c {
                Constraint::MinCount(n) => {
                    if (values.len() as u64) < *n {
                        report!("MinCount", None, format!("needs at least {n} value(s), found {}", values.len()), None);
                    }
                }
                Constraint::MaxCount(n) => {
                    if values.len() as u64 > *n {
                        report!("MaxCount", None, format!("allows at most {n} value(s), found {}", values.len()), None);
                    }
                }
                Constraint::Class(class) => {
                    for v in &values {
                        if !self.is_instance(v, class)? {
                            report!("Class", Some(v), format!("value is not an instance of {class}"), None);
                        }
                    }
                }
                Constraint::Datatype(dt) => {
                    for v in &values {
                        if !datatype_ok(v, dt) {
                            report!("Datatype", Some(v), format!("value is not a well-formed literal of datatype {dt}"), None);
                        }
                    }
                }
                Constraint::NodeKind(kind) => {
                    for v in &values {
                        if !node_kind_ok(v, kind) {
                            report!("NodeKind", Some(v), format!("value is not of node kind {kind}"), None);
                        }
                    }
                }
                Constraint::MinInclusive(b) | Constraint::MaxInclusive(b) | Constraint::MinExclusive(b) | Constraint::MaxExclusive(b) => {
                    let (name, ok): (&str, fn(f64, f64) -> bool) = match c {
                        Constraint::MinInclusive(_) => ("MinInclusive", |v, b| v >= b),
                        Constraint::MaxInclusive(_) => ("MaxInclusive", |v, b| v <= b),
                        Constraint::MinExclusive(_) => ("MinExclusive", |v, b| v > b),
                        _ => ("MaxExclusive", |v, b| v < b),
                    };
                    for v in &values {
                        let passes = match (numeric(v), b.value().parse::<f64>()) {
                            (Some(x), Ok(bound)) => ok(x, bound),
                            _ => false,
                        };
                        if !passes {
                            report!(name, Some(v), format!("value fails the bound {} {}", name, b.value()), None);
                        }
                    }
                }
                Constraint::MinLength(n) | Constraint::MaxLength(n) => {
                    for v in &values {
                        let len = match v {
                            Term::Literal(l) => Some(l.value().chars().count() as u64),
                            Term::NamedNode(n) => Some(n.as_str().chars().count() as u64),
                            _ => None,
                        };
                        let is_min = matches!(c, Constraint::MinLength(_));
                        let passes = len.is_some_and(|l| if is_min { l >= *n } else { l <= *n });
                        if !passes {
                            let name = if is_min { "MinLength" } else { "MaxLength" };
                            report!(name, Some(v), format!("string length fails {name} {n}"), None);
                        }
                    }
                }
                Constraint::Pattern(re, src) => {
                    for v in &values {
                        let text = match v {
                            Term::Literal(l) => Some(l.value()),
                            Term::NamedNode(n) => Some(n.as_str()),
                            _ => None,
                        };
                        if !text.is_some_and(|t| re.is_match(t)) {
                            report!("Pattern", Some(v), format!("value does not match /{src}/"), None);
                        }
                    }
                }
                Constraint::In(allowed) => {
                    for v in &values {
                        if !allowed.contains(v) {
                            let list: Vec<String> = allowed.iter().map(Term::to_string).collect();
                            report!("In", Some(v), format!("value is not one of {}", list.join(", ")), None);
                        }
                    }
                }
                Constraint::HasValue(x) => {
                    if !values.contains(x) {
                        report!("HasValue", None, format!("{x} is missing"), None);
                    }
                }
                Constraint::Node(i) => {
                    for v in &values {
                        let mut inner = Vec::new();
                        self.check(*i, v, &mut inner)?;
                        if !inner.is_empty() {
                            // Each inner result by its own sh:message where the
                            // shape gives one (else what was compared), with its
                            // value; a nested sh:node failure by its own chain,
                            // so the innermost reason reaches the user.
                            let why: Vec<String> = inner
                                .iter()
                                .take(3)
                                .map(|r| {
                                    let mut w = if r.component == "sh:NodeConstraintComponent" { r.detail.clone() } else { r.message.clone() };
                                    if let Some(val) = r.value.as_ref().filter(|val| **val != v.to_string() && !val.starts_with("_:")) {
                                        w.push_str(&format!(" (value {val})"));
                                    }
                                    match &r.path {
                                        Some(p) => format!("{p}: {w}"),
                                        None => w,
                                    }
                                })
                                .collect();
                            report!("Node", Some(v), format!("value does not conform to {}: {}", self.shapes.shapes[*i].node, why.join("; ")), None);
                        }
                    }
                }
                Constraint::Property(i) => {
                    for v in &values {
                        self.check(*i, v, &mut found)?;
                    }
                }
                Constraint::Not(i) => {
                    for v in &values {
                        if self.conforms(*i, v)? {
                            report!("Not", Some(v), format!("value conforms to {}, which it must not", self.shapes.shapes[*i].node), None);
                        }
                    }
                }
                Constraint::And(members) | Constraint::Or(members) | Constraint::Xone(members) => {
                    for v in &values {
                        let mut n_ok = 0;
                        for m in members {
                            if self.conforms(*m, v)? {
                                n_ok += 1;
                            }
                        }
                        let (name, passes) = match c {
                            Constraint::And(_) => ("And", n_ok == members.len()),
                            Constraint::Or(_) => ("Or", n_ok >= 1),
                            _ => ("Xone", n_ok == 1),
                        };
                        if !passes {
                            report!(name, if shape.path.is_some() { Some(v) } else { None }, format!("{n_ok} of {} alternatives hold (sh:{})", members.len(), name.to_lowercase()), None);
                        }
                    }
                }
                Constraint::Sparql { query, message } => {
                    let selected = self.sparql_selected(query)?;
                    for v in &values {
                        if let Some(hits) = selected.get(v) {
                            for value in hits {
                                report!("Sparql", value.as_ref(), "a SPARQL constraint selected this node".into(), message.as_deref());
                            }
                        }
                    }
                }
            }
        }
        out.extend(found);
        Ok(())
    }
}

fn numeric(t: &Term) -> Option<f64> {
    match t {
        Term::Literal(l) => {
            let dt = l.datatype().as_str();
            let numeric_types = ["integer", "decimal", "double", "float", "int", "long", "short", "nonNegativeInteger", "positiveInteger"];
            if numeric_types.iter().any(|n| dt == format!("{}{n}", vocab::XSD)) {
                l.value().parse().ok()
            } else {
                None
            }
        }
        _ => None,
    }
}

fn datatype_ok(v: &Term, dt: &NamedNode) -> bool {
    let Term::Literal(l) = v else { return false };
    if l.datatype() != dt.as_ref() {
        return false;
    }
    let lex = l.value();
    match dt.as_str().strip_prefix(vocab::XSD) {
        Some("integer") => {
            let s = lex.strip_prefix(['+', '-']).unwrap_or(lex);
            !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit())
        }
        Some("decimal") => {
            let s = lex.strip_prefix(['+', '-']).unwrap_or(lex);
            !s.is_empty() && s.bytes().filter(|b| *b == b'.').count() <= 1 && s.bytes().any(|b| b.is_ascii_digit()) && s.bytes().all(|b| b.is_ascii_digit() || b == b'.')
        }
        Some("double") | Some("float") => lex.parse::<f64>().is_ok() || matches!(lex, "INF" | "-INF" | "NaN"),
        Some("boolean") => matches!(lex, "true" | "false" | "1" | "0"),
        _ => true,
    }
}

fn node_kind_ok(v: &Term, kind: &NamedNode) -> bool {
    let k = kind.as_str().strip_prefix(vocab::SH).unwrap_or("");
    match v {
        Term::NamedNode(_) => matches!(k, "IRI" | "BlankNodeOrIRI" | "IRIOrLiteral"),
        Term::BlankNode(_) => matches!(k, "BlankNode" | "BlankNodeOrIRI" | "BlankNodeOrLiteral"),
        Term::Literal(_) => matches!(k, "Literal" | "BlankNodeOrLiteral" | "IRIOrLiteral"),
        #[allow(unreachable_patterns)]
        _ => false,
    }
}

/// Validates every target of every shape; with `focus`, only those focus
/// nodes, found from their own types and triples rather than by enumerating
/// every instance in the store (how a load stays proportional to its size).
pub(crate) fn validate(view: &dyn View, focus: Option<&std::collections::HashSet<Term>>) -> Result<ValidationReport, StoreError> {
    let shapes = Shapes::parse(view)?;
    let ctx = Ctx { view, shapes: &shapes, superclasses: RefCell::new(HashMap::default()), sparql_results: RefCell::new(HashMap::default()) };
    let mut report = ValidationReport::default();
    match focus {
        None => {
            for (idx, shape) in shapes.shapes.iter().enumerate() {
                let mut targets: Vec<Term> = Vec::new();
                for t in &shape.targets {
                    match t {
                        Target::Class(c) => targets.extend(ctx.instances(c)?),
                        Target::Node(n) => targets.push(n.clone()),
                        Target::SubjectsOf(p) => targets.extend(view.with_predicate(p)?.into_iter().map(|(s, _)| s)),
                        Target::ObjectsOf(p) => targets.extend(view.with_predicate(p)?.into_iter().map(|(_, o)| o)),
                    }
                }
                let mut seen = HashSet::default();
                targets.retain(|t| seen.insert(t.clone()));
                for t in targets {
                    report.checks += 1;
                    ctx.check(idx, &t, &mut report.results)?;
                }
            }
        }
        Some(focus) => {
            let targeted: Vec<usize> = (0..shapes.shapes.len()).filter(|&i| !shapes.shapes[i].targets.is_empty()).collect();
            // Shapes targeted by class alone apply by a node's types: that
            // answer is cached per set of types (a plan graph has 100,000
            // nodes of a dozen kinds). The others are asked node by node.
            let (by_class, other): (Vec<usize>, Vec<usize>) = targeted.iter().partition(|&&i| shapes.shapes[i].targets.iter().all(|t| matches!(t, Target::Class(_))));
            let mut for_types: HashMap<Vec<Term>, Rc<Vec<usize>>> = HashMap::default();
            let rdf_type = iri(vocab::RDF_TYPE);
            // Results are sorted at the end; the visiting order does not matter.
            for node in focus.iter() {
                let mut types = view.objects(node, &rdf_type)?;
                types.sort_by_key(|a| a.to_string());
                let applicable = match for_types.get(&types) {
                    Some(a) => Rc::clone(a),
                    None => {
                        let mut classes: HashSet<Term> = HashSet::default();
                        for t in &types {
                            classes.extend(ctx.super_closure(t)?.iter().cloned());
                        }
                        let a: Rc<Vec<usize>> = Rc::new(by_class.iter().copied().filter(|&i| shapes.shapes[i].targets.iter().any(|t| matches!(t, Target::Class(c) if classes.contains(c)))).collect());
                        for_types.insert(types, Rc::clone(&a));
                        a
                    }
                };
                for &idx in applicable.iter() {
                    report.checks += 1;
                    ctx.check(idx, node, &mut report.results)?;
                }
                for &idx in &other {
                    let mut applies = false;
                    for t in &shapes.shapes[idx].targets {
                        applies |= match t {
                            Target::Class(c) => ctx.is_instance(node, c)?,
                            Target::Node(n) => n == node,
                            Target::SubjectsOf(p) => !view.objects(node, p)?.is_empty(),
                            Target::ObjectsOf(p) => !view.subjects(p, node)?.is_empty(),
                        };
                    }
                    if applies {
                        report.checks += 1;
                        ctx.check(idx, node, &mut report.results)?;
                    }
                }
            }
        }
    }
    report.results.sort_by(|a, b| (&a.focus, &a.path, &a.component).cmp(&(&b.focus, &b.path, &b.component)));
    Ok(report)
}
