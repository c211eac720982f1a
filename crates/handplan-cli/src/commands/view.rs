//! `view`: one self-contained HTML page that plays a plan (no network, no server): a paper
//! hand's (`handplan plan`) or a chain hand's (`handplan grasp`, [`super::view_chain`]).

use std::path::Path;

use crate::output::{CommandResult, Failure, Outputs};

const TEMPLATE: &str = include_str!("../../viewer/template.html");
const CSS: &str = include_str!("../../viewer/viewer.css");
const JS: &str = include_str!("../../viewer/viewer.js");
/// The viewer of chain plans (`handplan grasp`'s), which uses the first's helpers.
const CHAIN_JS: &str = include_str!("../../viewer/viewer-chain.js");

/// The viewer page for a plan.
pub fn page(plan: &serde_json::Value) -> String {
    // The plan goes into a <script> element, where `</script>` would end it and `<!--` would
    // change how the browser reads the rest; JSON has `<` only inside strings, where `\u003c`
    // is the same character.
    let data = plan.to_string().replace('<', "\\u003c");
    TEMPLATE
        .replacen("/*HANDPLAN_CSS*/", CSS, 1)
        .replacen("/*HANDPLAN_JS*/", &format!("{JS}\n{CHAIN_JS}"), 1)
        .replacen("/*HANDPLAN_PLAN_JSON*/", &data, 1)
}

/// `handplan view`.
pub fn run(plan_path: &Path, output: &Path, json: bool) -> CommandResult {
    let value = match crate::input::read_chain_hand_plan(plan_path, json)? {
        Some((plan, hand)) => super::view_chain::chain_view(&plan, &hand)
            .map_err(|e| Failure::new("invalid_plan", e, json))?,
        None => {
            let (plan, _) = crate::input::read_typed_plan(plan_path, json)?;
            serde_json::to_value(&plan)
                .map_err(|e| Failure::new("io", format!("cannot encode the plan: {e}"), json))?
        }
    };
    let mut outputs = Outputs::new(json);
    outputs.input(plan_path);
    outputs.stage_bytes(output, page(&value).as_bytes())?;
    outputs.commit()?;
    if json {
        println!("{}", serde_json::json!({ "page": output }));
    } else {
        println!("wrote {} (open it in a browser)", output.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::page;

    #[test]
    fn markup_in_names_cannot_end_or_bend_the_script() {
        let hostile = "</script><!--<script>x";
        let plan = serde_json::json!({ "format": "handplan.plan/1", "hand": { "name": hostile } });
        let html = page(&plan);
        let open = r#"id="plan-data">"#;
        let start = html.find(open).expect("the data element") + open.len();
        let len = html[start..].find("</script>").expect("its end");
        let data = &html[start..start + len];
        // No `<` in the data: neither `</script>` nor `<!--` can occur in it, and the browser's
        // first `</script>` is the element's own; the data reads back as the same plan.
        assert!(!data.contains('<'), "{data}");
        let back: serde_json::Value = serde_json::from_str(data).unwrap();
        assert_eq!(back, plan);
    }
}
