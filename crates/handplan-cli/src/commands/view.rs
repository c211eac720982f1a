//! `view`: one self-contained HTML page that plays a plan (no network, no server).

use std::path::Path;

use crate::output::{write_file, CommandResult, Failure};

const TEMPLATE: &str = include_str!("../../viewer/template.html");
const CSS: &str = include_str!("../../viewer/viewer.css");
const JS: &str = include_str!("../../viewer/viewer.js");

/// Reads a plan file, checking that it is one.
pub fn read_plan(path: &Path, json: bool) -> Result<serde_json::Value, Failure> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        Failure::new(
            "io",
            format!("cannot read plan file {}: {e}", path.display()),
            json,
        )
    })?;
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
        Failure::new(
            "invalid_plan",
            format!(
                "{}:{}: not JSON ({e}); give a plan file written by `handplan plan`",
                path.display(),
                e.line()
            ),
            json,
        )
    })?;
    let format = value.get("format").and_then(|f| f.as_str());
    if format != Some(handplan::plan::PLAN_FORMAT) {
        return Err(Failure::new(
            "invalid_plan",
            format!(
                "{}: field `format` is {}; give a `{}` file written by `handplan plan`",
                path.display(),
                format.map_or("missing".to_string(), |f| format!("`{f}`")),
                handplan::plan::PLAN_FORMAT
            ),
            json,
        ));
    }
    for field in ["hand", "samples", "phases"] {
        if value.get(field).is_none() {
            return Err(Failure::new(
                "invalid_plan",
                format!("{}: field `{field}` is missing", path.display()),
                json,
            ));
        }
    }
    Ok(value)
}

/// The viewer page for a plan.
pub fn page(plan: &serde_json::Value) -> String {
    // `</` inside a <script> element would end it early; `<\/` is the same JSON string.
    let data = plan.to_string().replace("</", "<\\/");
    TEMPLATE
        .replacen("/*HANDPLAN_CSS*/", CSS, 1)
        .replacen("/*HANDPLAN_JS*/", JS, 1)
        .replacen("/*HANDPLAN_PLAN_JSON*/", &data, 1)
}

/// `handplan view`.
pub fn run(plan_path: &Path, output: &Path, json: bool) -> CommandResult {
    let plan = read_plan(plan_path, json)?;
    write_file(output, page(&plan).as_bytes(), json)?;
    if json {
        println!("{}", serde_json::json!({ "page": output }));
    } else {
        println!("wrote {} (open it in a browser)", output.display());
    }
    Ok(())
}
