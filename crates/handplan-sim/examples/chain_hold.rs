//! Replays a chain plan in rapier: `cargo run --release -p handplan-sim --example chain_hold --
//! HAND.toml PLAN.json [up|down|sideways]` (the hand file the plan was made with).

use handplan_sim::chain::{simulate_chain, ChainSimOptions, PalmFacing};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let [_, hand_file, plan_file, rest @ ..] = &args[..] else {
        return Err("usage: chain_hold HAND.toml PLAN.json [up|down|sideways]".into());
    };
    let text = std::fs::read_to_string(hand_file)?;
    let spec = handplan::tree::sidecar::parse_mjcf_hand(&text, hand_file)?;
    let dir = std::path::Path::new(hand_file)
        .parent()
        .unwrap_or(std::path::Path::new("."));
    let xml = std::fs::read_to_string(dir.join(&spec.mjcf))?;
    let mut tree = if spec.urdf {
        handplan::tree::urdf::from_urdf_str(&xml, &spec.mjcf)?
    } else {
        handplan::tree::mjcf::from_mjcf_str(&xml, &spec.mjcf)?
    };
    let model_dir = dir.join(&spec.mjcf);
    let model_dir = model_dir.parent().unwrap_or(dir);
    handplan::tree::mesh::resolve_meshes(&mut tree, model_dir, &spec.mjcf)?;
    let hand = handplan::tree::chain_hand::ChainHand::new(
        tree,
        &spec.name,
        &spec.palm_body,
        &spec.fingers,
    )?;
    let plan = handplan::plan::chain::ChainPlan::from_json_str(
        &std::fs::read_to_string(plan_file)?,
        plan_file,
    )?;
    let palm = match rest.first().map(String::as_str) {
        Some("down") => PalmFacing::Down,
        Some("sideways") => PalmFacing::Sideways,
        _ => PalmFacing::Up,
    };
    let report = simulate_chain(
        &plan,
        &hand,
        &ChainSimOptions {
            palm,
            ..Default::default()
        },
    )?;
    println!("{}", serde_json::to_string(&report)?);
    Ok(())
}
