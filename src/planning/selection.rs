//! A21: combine the knowledge the store evaluated (requirements, checks,
//! fired rules) into one decision per (characteristic, sensor), the
//! assignments and configurations, and the gaps — each with its reason and
//! the numbers compared.
//!
//! Ranking: a sensor passes when every check passes and no MustNot rule
//! fired (a MustNot that cannot be evaluated rejects too, saying what is
//! missing). Among those, a Must rule wins; then the highest desirability
//! of the May rules that fired (0.5 when none did); then the smaller sensor
//! error; then the IRI, so the outcome never depends on hash order.

use std::collections::{BTreeMap, HashMap};

use super::inputs::{local, Effect, FeatureGeom, FiredRule, Requirement, SensorCheck, SensorInfo};
use super::{Configuration, Gap, SensorKind};

/// Desirability of a sensor for which no May rule fired.
pub const NEUTRAL_DESIRABILITY: f64 = 0.5;

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    Chosen,
    Candidate,
    Rejected,
}

impl Verdict {
    pub fn local_name(self) -> &'static str {
        match self {
            Verdict::Chosen => "Chosen",
            Verdict::Candidate => "Candidate",
            Verdict::Rejected => "Rejected",
        }
    }
}

/// One comparison made.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Check {
    pub kind: &'static str,
    pub passes: bool,
    pub reason: String,
}

/// The outcome for one (characteristic, sensor).
#[derive(Debug, Clone, serde::Serialize)]
pub struct Decision {
    pub characteristic: String,
    pub feature: String,
    pub sensor: String,
    pub verdict: Verdict,
    pub score: f64,
    pub reason: String,
    pub checks: Vec<Check>,
    /// IRIs of the rules that fired.
    pub fired: Vec<String>,
}

/// A sensor measuring a characteristic.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Assignment {
    pub characteristic: String,
    pub feature: String,
    pub sensor: String,
    pub configuration: Configuration,
    pub reason: String,
}

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Selection {
    pub decisions: Vec<Decision>,
    pub assignments: Vec<Assignment>,
    pub gaps: Vec<Gap>,
}

fn class_of(kind: Option<SensorKind>) -> &'static str {
    match kind {
        Some(SensorKind::Laser) => "LaserLineScanner",
        Some(SensorKind::Probe) => "TouchTriggerProbe",
        Some(SensorKind::Confocal) => "ChromaticConfocalSensor",
        None => "",
    }
}

struct Eval<'a> {
    sensor: &'a SensorInfo,
    checks: Vec<Check>,
    rules: &'a [FiredRule],
    passes: bool,
    must: bool,
    score: f64,
    score_from: Option<String>,
    error_mm: f64,
}

fn evaluate<'a>(s: &'a SensorInfo, check: Option<&SensorCheck>, rules: &'a [FiredRule]) -> Eval<'a> {
    let mut checks = Vec::new();
    match check {
        Some(c) => {
            checks.push(Check { kind: "accuracy", passes: c.accuracy.0, reason: c.accuracy.1.clone() });
            checks.push(Check { kind: "scale", passes: c.scale.0, reason: c.scale.1.clone() });
            checks.push(Check { kind: "surface", passes: c.surface.0, reason: c.surface.1.clone() });
        }
        None => checks.push(Check { kind: "accuracy", passes: false, reason: "no check could be made (the sensor or the requirement lacks data)".into() }),
    }
    if s.kind.is_none() {
        checks.push(Check { kind: "applicability", passes: false, reason: "metrograph plans laser scanners, touch probes and confocal pens; this sensor is none of them".into() });
    }
    let mut must = false;
    let mut score: Option<(f64, String)> = None;
    for r in rules {
        match (r.effect, r.undetermined) {
            (Effect::MustNot, false) => checks.push(Check { kind: "rule", passes: false, reason: format!("MustNot rule '{}' fired: {}", r.label, r.comparisons) }),
            (Effect::MustNot, true) => checks.push(Check { kind: "rule", passes: false, reason: format!("MustNot rule '{}' cannot be evaluated: {}", r.label, r.comparisons) }),
            (Effect::Must, false) if r.configuration.is_none() => must = true,
            (Effect::May, false) if r.configuration.is_none() => {
                let d = r.desirability.unwrap_or(NEUTRAL_DESIRABILITY);
                if score.as_ref().is_none_or(|(b, _)| d > *b) {
                    score = Some((d, r.label.clone()));
                }
            }
            _ => {}
        }
    }
    let passes = checks.iter().all(|c| c.passes);
    Eval { sensor: s, passes, must, score: score.as_ref().map_or(NEUTRAL_DESIRABILITY, |s| s.0), score_from: score.map(|s| s.1), error_mm: check.and_then(|c| c.sensor_error_mm).unwrap_or(f64::INFINITY), checks, rules }
}

fn rank(a: &Eval, b: &Eval) -> std::cmp::Ordering {
    b.must.cmp(&a.must).then(b.score.total_cmp(&a.score)).then(a.error_mm.total_cmp(&b.error_mm)).then(a.sensor.iri.cmp(&b.sensor.iri))
}

fn score_text(e: &Eval) -> String {
    if e.must {
        "a Must rule".to_owned()
    } else {
        match &e.score_from {
            Some(l) => format!("desirability {} (rule '{l}')", e.score),
            None => format!("desirability {} (no preference rule fired)", e.score),
        }
    }
}

/// Decides every requirement. `features` gives pattern members; sensors
/// are the catalogue's.
pub fn select(reqs: &[Requirement], checks: &HashMap<(String, String), SensorCheck>, rules: &HashMap<(String, String), Vec<FiredRule>>, sensors: &BTreeMap<String, SensorInfo>, features: &BTreeMap<String, FeatureGeom>) -> Selection {
    let mut out = Selection::default();
    let none: Vec<FiredRule> = Vec::new();
    let mut patterns = Vec::new();
    for req in reqs {
        if let Some(p) = &req.problem {
            out.gaps.push(gap(req, p.clone()));
            continue;
        }
        if features.get(&req.feature).is_some_and(|f| f.is("FeaturePattern")) {
            patterns.push(req);
            continue;
        }
        let mut evals: Vec<Eval> = sensors
            .values()
            .map(|s| {
                let key = (req.characteristic.clone(), s.iri.clone());
                let fr = rules.get(&(req.feature.clone(), s.iri.clone())).map_or(&none[..], |v| &v[..]);
                evaluate(s, checks.get(&key), fr)
            })
            .collect();
        evals.sort_by(rank);
        let target = req.target_mm.unwrap_or(0.0);
        let passing: Vec<usize> = (0..evals.len()).filter(|&i| evals[i].passes).collect();
        let mut chosen: Vec<(usize, Configuration, String)> = Vec::new();
        if let Some(&best) = passing.first() {
            let e = &evals[best];
            let others: Vec<String> = passing[1..].iter().map(|&i| format!("{} ({})", evals[i].sensor.label, score_text(&evals[i]))).collect();
            let mut why = format!("{} passes every check ({}) and is preferred by {}", e.sensor.label, passed_summary(e), score_text(e));
            if !others.is_empty() {
                why.push_str(&format!(", ahead of {}", others.join(", ")));
            }
            chosen.push((best, Configuration::Complementary, why));
            // A Must rule asking for a competitive second sensor.
            for &i in &passing[1..] {
                if evals[i].rules.iter().any(|r| r.effect == Effect::Must && !r.undetermined && r.configuration.as_deref() == Some("Competitive")) {
                    chosen.push((i, Configuration::Competitive, format!("{} also measures it: a competitive Must rule fired", evals[i].sensor.label)));
                }
            }
            if chosen.len() > 1 {
                chosen[0].1 = Configuration::Competitive;
            }
        } else if target > 0.0 {
            // No single sensor is accurate enough: pool the sensors that
            // fail on accuracy alone (inverse-variance combination).
            let mut only_accuracy: Vec<usize> = (0..evals.len()).filter(|&i| evals[i].error_mm.is_finite() && evals[i].checks.iter().all(|c| c.passes || c.kind == "accuracy")).collect();
            only_accuracy.sort_by(|&a, &b| evals[a].error_mm.total_cmp(&evals[b].error_mm));
            let mut inv = 0.0;
            for (n, &i) in only_accuracy.iter().enumerate() {
                inv += 1.0 / (evals[i].error_mm * evals[i].error_mm);
                let pooled = 1.0 / inv.sqrt();
                if n >= 1 && pooled <= target {
                    let used = &only_accuracy[..=n];
                    let names: Vec<String> = used.iter().map(|&k| format!("{} {} mm", evals[k].sensor.label, evals[k].error_mm)).collect();
                    let why = format!("no sensor alone reaches the target uncertainty {target} mm; combined ({}) their uncertainty is {:.6} mm <= {target} mm", names.join(", "), pooled);
                    for &k in used {
                        chosen.push((k, Configuration::Competitive, why.clone()));
                    }
                    break;
                }
            }
        }
        // A cooperative guide for the chosen sensor's class.
        let mut guides: Vec<(usize, String)> = Vec::new();
        if let Some((best, _, _)) = chosen.first() {
            let cls = class_of(evals[*best].sensor.kind);
            for (i, e) in evals.iter().enumerate() {
                if chosen.iter().any(|c| c.0 == i) {
                    continue;
                }
                let guiding = e.rules.iter().find(|r| !r.undetermined && r.configuration.as_deref() == Some("Cooperative") && r.guides.as_deref().map(local) == Some(cls));
                let fit = e.checks.iter().all(|c| c.passes || c.kind == "accuracy");
                if let (Some(r), true) = (guiding, fit) {
                    guides.push((i, format!("{} guides {}: rule '{}' (cooperative configuration)", e.sensor.label, evals[*best].sensor.label, r.label)));
                }
            }
        }
        for (i, e) in evals.iter().enumerate() {
            let verdict = if chosen.iter().any(|c| c.0 == i) || guides.iter().any(|g| g.0 == i) {
                Verdict::Chosen
            } else if e.passes {
                Verdict::Candidate
            } else {
                Verdict::Rejected
            };
            let reason = if let Some(c) = chosen.iter().find(|c| c.0 == i) {
                c.2.clone()
            } else if let Some(g) = guides.iter().find(|g| g.0 == i) {
                g.1.clone()
            } else if e.passes {
                format!("{} passes every check but ranks lower ({})", e.sensor.label, score_text(e))
            } else {
                let failed: Vec<String> = e.checks.iter().filter(|c| !c.passes).map(|c| format!("{}: {}", c.kind, c.reason)).collect();
                format!("{} is rejected: {}", e.sensor.label, failed.join("; "))
            };
            out.decisions.push(Decision {
                characteristic: req.characteristic.clone(),
                feature: req.feature.clone(),
                sensor: e.sensor.iri.clone(),
                verdict,
                score: e.score,
                reason,
                checks: e.checks.clone(),
                fired: e.rules.iter().filter(|r| !r.undetermined).map(|r| r.rule.clone()).collect(),
            });
        }
        for (i, conf, why) in chosen.iter().map(|(i, c, w)| (*i, *c, w.clone())).chain(guides.iter().map(|(i, w)| (*i, Configuration::Cooperative, w.clone()))) {
            out.assignments.push(Assignment { characteristic: req.characteristic.clone(), feature: req.feature.clone(), sensor: evals[i].sensor.iri.clone(), configuration: conf, reason: why });
        }
        if chosen.is_empty() {
            let why: Vec<String> = evals
                .iter()
                .map(|e| {
                    let failed: Vec<String> = e.checks.iter().filter(|c| !c.passes).map(|c| format!("{}: {}", c.kind, c.reason)).collect();
                    format!("{} ({})", e.sensor.label, failed.join("; "))
                })
                .collect();
            out.gaps.push(gap(req, format!("cannot be measured with this catalogue: {}", why.join(" | "))));
        }
    }
    // A pattern's characteristic is evaluated from its members' steps: all
    // members must be measured by one sensor, accurate enough for it.
    for req in patterns {
        let members = &features[&req.feature].members;
        let mut sensors_used: Vec<&str> = Vec::new();
        for m in members {
            for a in out.assignments.iter().filter(|a| &a.feature == m && a.configuration != Configuration::Cooperative) {
                if !sensors_used.contains(&a.sensor.as_str()) {
                    sensors_used.push(&a.sensor);
                }
            }
        }
        let unplanned: Vec<&str> = members.iter().filter(|m| !out.assignments.iter().any(|a| &a.feature == *m)).map(|m| local(m)).collect();
        let verdict = match (members.is_empty(), unplanned.is_empty(), sensors_used.as_slice()) {
            (true, _, _) => Err("the pattern has no mg:patternMember".to_owned()),
            (_, false, _) => Err(format!("members {} are not planned", unplanned.join(", "))),
            (_, true, [one]) => {
                let c = checks.get(&(req.characteristic.clone(), one.to_string()));
                match c {
                    Some(c) if c.accuracy.0 => Ok((one.to_string(), c.accuracy.1.clone())),
                    Some(c) => Err(format!("the members' sensor fails accuracy for the pattern: {}", c.accuracy.1)),
                    None => Err("no accuracy check for the members' sensor".to_owned()),
                }
            }
            _ => Err(format!("members are measured by {} different sensors", sensors_used.len())),
        };
        match verdict {
            Ok((s, acc)) => {
                let label = sensors.get(&s).map_or(s.clone(), |x| x.label.clone());
                out.assignments.push(Assignment {
                    characteristic: req.characteristic.clone(),
                    feature: req.feature.clone(),
                    sensor: s.clone(),
                    configuration: Configuration::Complementary,
                    reason: format!("evaluated from the steps of its {} members, all measured by {label}; accuracy: {acc}", members.len()),
                });
            }
            Err(m) => out.gaps.push(gap(req, format!("pattern cannot be evaluated: {m}"))),
        }
    }
    out
}

fn passed_summary(e: &Eval) -> String {
    e.checks.iter().filter(|c| c.kind == "accuracy").map(|c| c.reason.clone()).collect::<Vec<_>>().join("; ")
}

fn gap(req: &Requirement, reason: String) -> Gap {
    Gap { characteristic: req.characteristic.clone(), characteristic_label: req.label.clone(), feature: req.feature.clone(), reason }
}
