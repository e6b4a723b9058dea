//! A checker for the DMIS statements metrograph writes (no public DMIS
//! parser exists to test against). Each line is one statement of the
//! grammar below, or a `$$` comment; labels are defined before use and once;
//! MEAS blocks hold only GOTO and PTMEAS with the announced point count;
//! every tolerance is reported exactly once (OUTPUT or an MG-EVALUATE
//! comment); the program opens with DMISMN and ends with ENDFIL.
//!
//! ```text
//! program   := DMISMN stmt* ENDFIL
//! DMISMN    := "DMISMN/'" text "'," version
//! UNITS     := "UNITS/MM,ANGDEG"
//! SNSDEF    := "S(" L ")=SNSDEF/PROBE,INDEX,POL," num{7}            (A, B, x, y, z… direction, diameter, length)
//! FEAT      := "F(" L ")=FEAT/" (PLANE,CART,num{6} | CYLNDR,(INNER|OUTER),CART,num{8} | PATERN,F(L){,F(L)} | GSURF)
//! DATDEF    := "DATDEF/FA(" L "),DAT(" L ")"
//! TOL       := "T(" L ")=TOL/" KIND "," num {"," num | ",DAT(" L ")" | ",2D" | ",3D"}
//! SNSLCT    := "SNSLCT/S(" L ")"      SNSET := "SNSET/" (APPRCH|RETRCT) "," num
//! MEAS      := "MEAS/" (PLANE|CYLNDR|GSURF) ",F(" L ")," int  (GOTO | PTMEAS)* "ENDMES"
//! GOTO      := "GOTO/" num "," num "," num
//! PTMEAS    := "PTMEAS/CART," num{6}
//! OUTPUT    := "OUTPUT/FA(" L "),TA(" L ")"
//! comment   := "$$" text     (MG-EVALUATE F(L) T(L) … reports a tolerance)
//! ```

use std::collections::{HashMap, HashSet};

use regex::Regex;

/// What a valid program contains.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    pub statements: usize,
    pub features: usize,
    pub tolerances: usize,
    pub points: usize,
    pub comments: usize,
}

const NUM: &str = r"-?\d+(?:\.\d+)?";
const LABEL: &str = r"[A-Z][A-Z0-9_]{0,63}";

struct Grammar {
    dmismn: Regex,
    units: Regex,
    snsdef: Regex,
    feat: Regex,
    datdef: Regex,
    tol: Regex,
    snslct: Regex,
    snset: Regex,
    meas: Regex,
    goto: Regex,
    ptmeas: Regex,
    output: Regex,
    evaluate: Regex,
    label_ref: Regex,
}

fn grammar() -> Grammar {
    let r = |s: String| Regex::new(&format!("^{s}$")).expect("grammar regex");
    let nums = |k: usize| vec![NUM; k].join(",");
    Grammar {
        dmismn: r(r"DMISMN/'[^']*',\d{2}\.\d".to_owned()),
        units: r("UNITS/MM,ANGDEG".to_owned()),
        snsdef: r(format!(r"S\(({LABEL})\)=SNSDEF/PROBE,INDEX,POL,{}", nums(7))),
        feat: r(format!(r"F\(({LABEL})\)=FEAT/(?:PLANE,CART,{}|CYLNDR,(?:INNER|OUTER),CART,{}|PATERN,F\({LABEL}\)(?:,F\({LABEL}\))*|GSURF)", nums(6), nums(8))),
        datdef: r(format!(r"DATDEF/FA\(({LABEL})\),DAT\(({LABEL})\)")),
        tol: r(format!(r"T\(({LABEL})\)=TOL/(?:DIAM|RAD|DISTB|WIDTH|ANGL|FLAT|STRGHT|CIRLTY|CYLCTY|PROFL|PROFS|PARLEL|PERP|ANGLB|POS|COAXL|SYM|CRNOUT|TRNOUT)(?:,(?:2D|3D))?,{NUM}(?:,{NUM})?(?:,DAT\({LABEL}\))*")),
        snslct: r(format!(r"SNSLCT/S\(({LABEL})\)")),
        snset: r(format!(r"SNSET/(?:APPRCH|RETRCT),{NUM}")),
        meas: r(format!(r"MEAS/(?:PLANE|CYLNDR|GSURF),F\(({LABEL})\),(\d+)")),
        goto: r(format!("GOTO/{}", nums(3))),
        ptmeas: r(format!("PTMEAS/CART,{}", nums(6))),
        output: r(format!(r"OUTPUT/FA\(({LABEL})\),TA\(({LABEL})\)")),
        evaluate: Regex::new(&format!(r"^\$\$ MG-EVALUATE F\(({LABEL})\) T\(({LABEL})\)")).expect("regex"),
        label_ref: Regex::new(&format!(r"(F|DAT|S)\(({LABEL})\)")).expect("regex"),
    }
}

/// Checks a program; `Err` lists every violation with its line number.
pub fn check(text: &str) -> Result<Summary, Vec<String>> {
    let g = grammar();
    let mut errs = Vec::new();
    let mut sum = Summary { statements: 0, features: 0, tolerances: 0, points: 0, comments: 0 };
    let mut defined: HashMap<&str, HashSet<String>> = HashMap::new();
    let mut reported: HashMap<String, usize> = HashMap::new();
    let mut tolerances: Vec<String> = Vec::new();
    let mut in_meas: Option<(usize, usize, usize)> = None; // (line, announced, seen)
    let mut first = true;
    let mut ended = false;
    let lines: Vec<&str> = text.lines().collect();
    for (k, raw) in lines.iter().enumerate() {
        let no = k + 1;
        let line = raw.trim_end();
        if line.is_empty() {
            continue;
        }
        if ended {
            errs.push(format!("line {no}: statement after ENDFIL"));
            continue;
        }
        if let Some(rest) = line.strip_prefix("$$") {
            sum.comments += 1;
            if let Some(c) = g.evaluate.captures(line) {
                *reported.entry(c[2].to_owned()).or_default() += 1;
            }
            let _ = rest;
            continue;
        }
        sum.statements += 1;
        if first {
            if !g.dmismn.is_match(line) {
                errs.push(format!("line {no}: a program starts with DMISMN/'name',version"));
            }
            first = false;
            continue;
        }
        let check_refs = |errs: &mut Vec<String>, s: &str, defined: &HashMap<&str, HashSet<String>>, skip_first: bool| {
            for (i, c) in g.label_ref.captures_iter(s).enumerate() {
                if skip_first && i == 0 {
                    continue;
                }
                let kind = match &c[1] {
                    "F" => "F",
                    "DAT" => "D",
                    _ => "S",
                };
                if !defined.get(kind).is_some_and(|d| d.contains(&c[2])) {
                    errs.push(format!("line {no}: {}({}) is used before it is defined", &c[1], &c[2]));
                }
            }
        };
        if let Some((start, announced, seen)) = in_meas.as_mut() {
            if g.goto.is_match(line) {
                continue;
            }
            if g.ptmeas.is_match(line) {
                *seen += 1;
                sum.points += 1;
                continue;
            }
            if line == "ENDMES" {
                if seen != announced {
                    errs.push(format!("line {start}: MEAS announces {announced} points but {seen} follow"));
                }
                in_meas = None;
                continue;
            }
            errs.push(format!("line {no}: only GOTO and PTMEAS may stand inside a MEAS block (`{line}`)"));
            continue;
        }
        fn define(defined: &mut HashMap<&'static str, HashSet<String>>, kind: &'static str, l: &str, errs: &mut Vec<String>, no: usize) {
            if !defined.entry(kind).or_default().insert(l.to_owned()) {
                errs.push(format!("line {no}: {kind}({l}) is defined twice"));
            }
        }
        if line == "ENDFIL" {
            ended = true;
        } else if g.units.is_match(line) || g.snset.is_match(line) {
        } else if let Some(c) = g.snsdef.captures(line) {
            define(&mut defined, "S", &c[1], &mut errs, no);
        } else if let Some(c) = g.feat.captures(line) {
            check_refs(&mut errs, line, &defined, true);
            define(&mut defined, "F", &c[1], &mut errs, no);
            sum.features += 1;
        } else if let Some(c) = g.datdef.captures(line) {
            check_refs(&mut errs, &format!("F({})", &c[1]), &defined, false);
            define(&mut defined, "D", &c[2], &mut errs, no);
        } else if let Some(c) = g.tol.captures(line) {
            check_refs(&mut errs, line, &defined, true);
            define(&mut defined, "T", &c[1], &mut errs, no);
            tolerances.push(c[1].to_owned());
            sum.tolerances += 1;
        } else if g.snslct.is_match(line) {
            check_refs(&mut errs, line, &defined, false);
        } else if let Some(c) = g.meas.captures(line) {
            check_refs(&mut errs, line, &defined, false);
            in_meas = Some((no, c[2].parse().unwrap_or(usize::MAX), 0));
        } else if let Some(c) = g.output.captures(line) {
            check_refs(&mut errs, &format!("F({})", &c[1]), &defined, false);
            *reported.entry(c[2].to_owned()).or_default() += 1;
        } else {
            errs.push(format!("line {no}: not a statement of the grammar: `{line}`"));
        }
    }
    if in_meas.is_some() {
        errs.push("a MEAS block is not closed by ENDMES".into());
    }
    if !ended {
        errs.push("the program does not end with ENDFIL".into());
    }
    for t in &tolerances {
        match reported.get(t).copied().unwrap_or(0) {
            1 => {}
            n => errs.push(format!("tolerance T({t}) is reported {n} times (exactly once expected)")),
        }
    }
    for t in reported.keys() {
        if !tolerances.contains(t) {
            errs.push(format!("T({t}) is reported but never defined"));
        }
    }
    if errs.is_empty() {
        Ok(sum)
    } else {
        Err(errs)
    }
}

#[cfg(test)]
mod tests {
    use super::check;

    fn ok(body: &str) -> String {
        format!("DMISMN/'t',05.3\nUNITS/MM,ANGDEG\n{body}ENDFIL\n")
    }

    #[test]
    fn dmis_grammar_accepts_and_refuses() {
        let good = ok("S(P)=SNSDEF/PROBE,INDEX,POL,0.0,0.0,0.0,0.0,1.0,2.0,40.0\nF(A)=FEAT/PLANE,CART,0,0,0,0,0,1\nT(FL)=TOL/FLAT,0.05\nSNSLCT/S(P)\nMEAS/PLANE,F(A),1\nGOTO/0,0,4\nPTMEAS/CART,0,0,0,0,0,1\nENDMES\nOUTPUT/FA(A),TA(FL)\n");
        let s = check(&good).unwrap();
        assert_eq!((s.features, s.tolerances, s.points), (1, 1, 1));
        // (program, a fragment of the expected complaint)
        let cases = [
            (good.replace("OUTPUT/FA(A),TA(FL)\n", ""), "reported 0 times"),
            (good.replace("OUTPUT/FA(A),TA(FL)\n", "OUTPUT/FA(A),TA(FL)\nOUTPUT/FA(A),TA(FL)\n"), "reported 2 times"),
            (good.replace("MEAS/PLANE,F(A),1", "MEAS/PLANE,F(A),2"), "announces 2 points"),
            (good.replace("SNSLCT/S(P)", "SNSLCT/S(Q)"), "S(Q) is used before"),
            (good.replace("ENDFIL\n", ""), "ENDFIL"),
            (good.replace("TOL/FLAT,0.05", "TOL/FLATNESS,0.05"), "not a statement"),
            (good.replace("DMISMN/'t',05.3", "UNITS/MM,ANGDEG"), "starts with DMISMN"),
        ];
        for (prog, want) in cases {
            let e = check(&prog).unwrap_err().join(" | ");
            assert!(e.contains(want), "{want}: {e}");
        }
    }
}
