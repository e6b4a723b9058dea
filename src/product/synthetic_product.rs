//! Synthetic product models of any size, for benchmarks and scale tests:
//! a plate with `n` features (holes, planes, bosses in turn), each with two
//! or three characteristics, written as Turtle.

use std::fmt::Write as _;

use crate::turtle_text::num;

/// A product model with `n_features` features under workpiece `iri`.
pub fn synthetic_product_turtle(iri: &str, n_features: usize) -> String {
    let mut s = String::with_capacity(n_features * 1600);
    s.push_str("@prefix mg: <https://w3id.org/metrograph#> .\n@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .\n@prefix dcterms: <http://purl.org/dc/terms/> .\n@prefix qudt: <http://qudt.org/schema/qudt/> .\n@prefix unit: <http://qudt.org/vocab/unit/> .\n\n");
    let _ = writeln!(s, "<{iri}> a mg:Workpiece ; dcterms:identifier \"SYN-{n_features}\" ; dcterms:title \"synthetic plate with {n_features} features\"@en ; mg:version \"1\" ; mg:unitOfLength unit:MilliM ; mg:hasDatum <{iri}/datum/A> .");
    let _ = writeln!(s, "<{iri}/datum/A> a mg:Datum ; rdfs:label \"datum A\" ; mg:datumLabel \"A\" ; mg:datumFeature <{iri}/feature/0> .");
    let qv = |v: f64| format!("[ a qudt:QuantityValue ; qudt:numericValue {} ; qudt:unit unit:MilliM ]", num(v));
    let pt = |x: f64, y: f64, z: f64| format!("[ a mg:CartesianPoint ; mg:x {} ; mg:y {} ; mg:z {} ; qudt:unit unit:MilliM ]", num(x), num(y), num(z));
    let dir = "[ a mg:Direction ; mg:x 0E0 ; mg:y 0E0 ; mg:z 1E0 ]";
    for i in 0..n_features {
        let f = format!("<{iri}/feature/{i}>");
        let (x, y) = ((i % 100) as f64 * 12.0, (i / 100) as f64 * 12.0);
        let _ = writeln!(s, "<{iri}> mg:hasFeature {f} .");
        match i % 3 {
            0 => {
                let _ = writeln!(
                    s,
                    "{f} a mg:PlaneFeature ; rdfs:label \"plane {i}\" ; mg:surfaceCondition mg:Machined ; mg:nominalPoint {} ; mg:nominalNormal {dir} ; mg:nominalArea [ a qudt:QuantityValue ; qudt:numericValue 1E2 ; qudt:unit unit:MilliM2 ] .",
                    pt(x, y, 10.0)
                );
                let _ = writeln!(s, "<{iri}/c/{i}-flatness> a mg:Flatness ; rdfs:label \"plane {i} flatness\" ; mg:appliesTo {f} ; mg:toleranceValue {} .", qv(0.01 + (i % 7) as f64 * 0.01));
                let _ = writeln!(s, "<{iri}/c/{i}-parallelism> a mg:Parallelism ; rdfs:label \"plane {i} parallelism\" ; mg:appliesTo {f} ; mg:toleranceValue {} ; mg:primaryDatum <{iri}/datum/A> .", qv(0.05));
            }
            1 => {
                let d = 4.0 + (i % 5) as f64;
                let _ = writeln!(
                    s,
                    "{f} a mg:Hole ; rdfs:label \"hole {i}\" ; mg:isInternal true ; mg:surfaceCondition mg:Machined ; mg:axisPoint {} ; mg:axisDirection {dir} ; mg:nominalDiameter {} ; mg:nominalLength {} .",
                    pt(x, y, 0.0),
                    qv(d),
                    qv(10.0)
                );
                let _ = writeln!(
                    s,
                    "<{iri}/c/{i}-diameter> a mg:DiameterDimension ; rdfs:label \"hole {i} diameter\" ; mg:appliesTo {f} ; mg:nominalValue {} ; mg:upperDeviation {} ; mg:lowerDeviation {} .",
                    qv(d),
                    qv(0.012 * (1 + i % 4) as f64),
                    qv(0.0)
                );
                let _ = writeln!(s, "<{iri}/c/{i}-position> a mg:Position ; rdfs:label \"hole {i} position\" ; mg:appliesTo {f} ; mg:toleranceValue {} ; mg:diametralZone true ; mg:primaryDatum <{iri}/datum/A> .", qv(0.1));
                let _ = writeln!(s, "<{iri}/c/{i}-perpendicularity> a mg:Perpendicularity ; rdfs:label \"hole {i} perpendicularity\" ; mg:appliesTo {f} ; mg:toleranceValue {} ; mg:primaryDatum <{iri}/datum/A> .", qv(0.05));
            }
            _ => {
                let _ = writeln!(
                    s,
                    "{f} a mg:Boss ; rdfs:label \"boss {i}\" ; mg:isInternal false ; mg:surfaceCondition mg:Rough ; mg:axisPoint {} ; mg:axisDirection {dir} ; mg:nominalDiameter {} ; mg:nominalLength {} .",
                    pt(x, y, 10.0),
                    qv(8.0),
                    qv(5.0)
                );
                let _ = writeln!(s, "<{iri}/c/{i}-diameter> a mg:DiameterDimension ; rdfs:label \"boss {i} diameter\" ; mg:appliesTo {f} ; mg:nominalValue {} ; mg:upperDeviation {} ; mg:lowerDeviation {} .", qv(8.0), qv(0.1), qv(-0.1));
                let _ = writeln!(s, "<{iri}/c/{i}-profile> a mg:ProfileOfSurface ; rdfs:label \"boss {i} profile\" ; mg:appliesTo {f} ; mg:toleranceValue {} .", qv(0.2));
            }
        }
    }
    s
}
