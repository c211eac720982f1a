//! Reading the files a command takes: task, hand and plan files, each validated by the library
//! once for every command that reads it.

use std::path::{Path, PathBuf};

use handplan::plan::Plan;
use handplan::task::{HandSource, Task};
use handplan::Hand;

use crate::output::Failure;

/// The largest hand or task file read (bytes): such files are a few kB; a larger one is a
/// mistake (or an attack on memory), refused before it is read whole.
pub const MAX_MODEL_FILE_BYTES: u64 = 16 << 20;

/// The largest plan file read (bytes): about 3 million samples.
pub const MAX_PLAN_FILE_BYTES: u64 = 4 << 30;

/// Reads a text file (`what` names it in messages: `hand file`, `task file`, `plan file`),
/// refusing one larger than its kind's limit and naming the line of a byte that is not UTF-8.
pub fn read_text(path: &Path, what: &str, json: bool) -> Result<String, Failure> {
    use std::io::Read;
    let limit = if what == "plan file" {
        MAX_PLAN_FILE_BYTES
    } else {
        MAX_MODEL_FILE_BYTES
    };
    let fail = |reason: String| {
        Failure::new(
            "io",
            format!("cannot read {what} {}: {reason}", path.display()),
            json,
        )
    };
    let file = std::fs::File::open(path).map_err(|e| fail(e.to_string()))?;
    if file.metadata().map(|m| m.is_dir()).unwrap_or(false) {
        return Err(fail("it is a folder; give a file".into()));
    }
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| fail(e.to_string()))?;
    if bytes.len() as u64 > limit {
        return Err(fail(format!(
            "it is larger than {} MB, the most a {what} may be",
            limit >> 20
        )));
    }
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        Failure::new(
            "invalid_input",
            format!(
                "{}:{line}: byte {at} is not UTF-8 text; a {what} is UTF-8 text",
                path.display()
            ),
            json,
        )
    })
}

/// Loads the hand file at `path`, or the built-in BH-4.
pub fn load_hand(path: Option<&Path>, json: bool) -> Result<Hand, Failure> {
    match path {
        None => Ok(Hand::bh4()),
        Some(path) => Ok(load_hand_file(path, json)?.0),
    }
}

/// Loads the hand file at `path`, with the files it was read from (the hand file, and the MJCF
/// model an MJCF hand file names), which a command must not overwrite.
pub fn load_hand_file(path: &Path, json: bool) -> Result<(Hand, Vec<PathBuf>), Failure> {
    let text = read_text(path, "hand file", json)?;
    if is_urdf(path, &text) {
        let (hand, skipped) = handplan::tree::urdf::hand_from_urdf_str(
            &text,
            &path.display().to_string(),
            URDF_TOLERANCE_M,
        )
        .map_err(|e| Failure::from_error(&e, json))?;
        for note in skipped {
            eprintln!("note: {}: {note}", path.display());
        }
        return Ok((hand, vec![path.to_path_buf()]));
    }
    if handplan::tree::sidecar::is_mjcf_hand(&text) {
        return load_mjcf_hand(path, &text, json);
    }
    let hand = Hand::from_toml_str(&text, &path.display().to_string())
        .map_err(|e| Failure::from_error(&e, json))?;
    Ok((hand, vec![path.to_path_buf()]))
}

/// How far (m, and as a sine for directions) a URDF's chain may be from the paper's finger
/// structure to be read as one (the MJCF hand file's default).
const URDF_TOLERANCE_M: f64 = 1e-6;

/// Whether a hand path is a URDF model read alone: a `.urdf` file, or XML whose root is `<robot>`.
fn is_urdf(path: &Path, text: &str) -> bool {
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("urdf"));
    extension || {
        let start = text.trim_start();
        start.starts_with("<robot") || (start.starts_with("<?xml") && start.contains("<robot"))
    }
}

/// A kinematic model read whole, every body, joint and coupling of it: a URDF (as for
/// [`is_urdf`]) or else an MJCF model; with the files read (the model and its collision meshes),
/// which a command must not overwrite.
pub fn load_model_tree(
    path: &Path,
    json: bool,
) -> Result<(handplan::tree::KinematicTree, Vec<PathBuf>), Failure> {
    let text = read_text(path, "model file", json)?;
    let name = path.display().to_string();
    let mut tree = if is_urdf(path, &text) {
        handplan::tree::urdf::from_urdf_str(&text, &name)
    } else {
        handplan::tree::mjcf::from_mjcf_str(&text, &name)
    }
    .map_err(|e| Failure::from_error(&e, json))?;
    let model_dir = path.parent().unwrap_or(Path::new("."));
    let meshes = handplan::tree::mesh::resolve_meshes(&mut tree, model_dir, &name)
        .map_err(|e| Failure::from_error(&e, json))?;
    let mut files = vec![path.to_path_buf()];
    files.extend(meshes);
    Ok((tree, files))
}

/// An MJCF hand file (`handplan.mjcf-hand/1`) and the MJCF or URDF model it names (relative to it):
/// the paper's fingers found on the model's tree.
fn load_mjcf_hand(path: &Path, text: &str, json: bool) -> Result<(Hand, Vec<PathBuf>), Failure> {
    let fail = |e: handplan::Error| Failure::from_error(&e, json);
    let (spec, tree, model_files) = load_sidecar_model(path, text, json)?;
    // The palm: the file's [palm], else the model's palm box.
    let palm = match (&spec.palm, tree.body(&spec.palm_body)) {
        (Some(palm), _) => palm.clone(),
        (None, Some(body)) => tree.palm_box(body).ok_or_else(|| {
            Failure::from_error(
                &handplan::Error::InvalidHand {
                    source_name: path.display().to_string(),
                    line: None,
                    field: "palm".into(),
                    reason: format!(
                        "is not given, and the palm body `{}` has no unrotated collision box to \
                         take; give [palm] (shape = \"box\", half_extents_m, center_m)",
                        spec.palm_body
                    ),
                },
                json,
            )
        })?,
        // paper_hand names the missing body.
        (None, None) => handplan::hand::Palm::Box {
            half_extents_m: [0.01; 3],
            center_m: [0.0; 3],
        },
    };
    let (hand, found) = tree
        .paper_hand(
            &spec.name,
            &spec.palm_body,
            palm,
            &spec.fingers,
            spec.tolerance_m,
        )
        .map_err(fail)?;
    for (spec, finger) in spec.fingers.iter().zip(&found) {
        for note in &finger.shape_notes {
            eprintln!("note: {}: finger `{}`: {note}", path.display(), spec.name);
        }
        if let Some((tendon, k)) = &finger.tendon_coupling {
            eprintln!(
                "note: {}: finger `{}` plans with theta4 = {k} theta3 from the tendon `{tendon}` \
                 (its length shared equally by the two joints); give the finger a `coupling` to \
                 plan with another",
                path.display(),
                spec.name
            );
        }
    }
    let mut files = vec![path.to_path_buf()];
    files.extend(model_files);
    Ok((hand, files))
}

/// An MJCF hand file's spec and the model it names (relative to it), with the files read for it
/// (the model, then its collision meshes).
fn load_sidecar_model(
    path: &Path,
    text: &str,
    json: bool,
) -> Result<
    (
        handplan::tree::sidecar::MjcfHandFile,
        handplan::tree::KinematicTree,
        Vec<PathBuf>,
    ),
    Failure,
> {
    let fail = |e: handplan::Error| Failure::from_error(&e, json);
    let spec = handplan::tree::sidecar::parse_mjcf_hand(text, &path.display().to_string())
        .map_err(fail)?;
    let model_path = path.parent().unwrap_or(Path::new(".")).join(&spec.mjcf);
    let name = model_path.display().to_string();
    let mut tree = if spec.urdf {
        let xml = read_text(&model_path, "URDF model", json)?;
        handplan::tree::urdf::from_urdf_str(&xml, &name).map_err(fail)?
    } else {
        let xml = read_text(&model_path, "MJCF model", json)?;
        handplan::tree::mjcf::from_mjcf_str(&xml, &name).map_err(fail)?
    };
    let model_dir = model_path.parent().unwrap_or(Path::new("."));
    let meshes = handplan::tree::mesh::resolve_meshes(&mut tree, model_dir, &name).map_err(fail)?;
    let mut files = vec![model_path];
    files.extend(meshes);
    Ok((spec, tree, files))
}

/// A hand of chain fingers (any joints) from an MJCF hand file (`handplan.mjcf-hand/1`) and the
/// model it names, or from a URDF or MJCF model alone, its fingers found on it
/// ([`handplan::tree::found_hand`]); with the files read.
pub fn load_chain_hand(
    path: &Path,
    json: bool,
) -> Result<(handplan::tree::chain_hand::ChainHand, Vec<PathBuf>), Failure> {
    let text = read_text(path, "hand file", json)?;
    if !handplan::tree::sidecar::is_mjcf_hand(&text) {
        if is_urdf(path, &text) || is_mjcf(&text) {
            return load_bare_chain_hand(path, json);
        }
        return Err(Failure::new(
            "invalid_hand",
            format!(
                "{}: is neither a URDF or MJCF model nor an MJCF hand file; `handplan grasp` \
                 takes a model whose fingertips are colliding spheres, or a TOML with format = \
                 \"{}\" naming the hand's MJCF or URDF model, its palm body and its fingertips \
                 (see examples/hands/allegro_hand/allegro.toml)",
                path.display(),
                handplan::tree::sidecar::MJCF_HAND_FORMAT
            ),
            json,
        ));
    }
    let (spec, tree, model_files) = load_sidecar_model(path, &text, json)?;
    let mut hand = handplan::tree::chain_hand::ChainHand::new(
        tree,
        &spec.name,
        &spec.palm_body,
        &spec.fingers,
    )
    .map_err(|e| Failure::from_error(&e, json))?;
    hand.palm_normal = spec.palm_normal;
    for note in &hand.notes {
        eprintln!("note: {}: {note}", path.display());
    }
    let mut files = vec![path.to_path_buf()];
    files.extend(model_files);
    Ok((hand, files))
}

/// Whether `text` is MJCF: XML whose root is `<mujoco>`.
fn is_mjcf(text: &str) -> bool {
    let start = text.trim_start();
    start.starts_with("<mujoco") || (start.starts_with("<?xml") && start.contains("<mujoco"))
}

/// A chain hand from a URDF or MJCF model alone: its fingertips the end bodies with a colliding
/// sphere, its palm the deepest body they all hang from, its name the file's stem.
fn load_bare_chain_hand(
    path: &Path,
    json: bool,
) -> Result<(handplan::tree::chain_hand::ChainHand, Vec<PathBuf>), Failure> {
    let (tree, files) = load_model_tree(path, json)?;
    let source = path.display().to_string();
    let found = handplan::tree::found_hand::find_fingers(&tree, &source)
        .map_err(|e| Failure::from_error(&e, json))?;
    let name = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("hand")
        .to_string();
    let hand =
        handplan::tree::chain_hand::ChainHand::new(tree, &name, &found.palm_body, &found.fingers)
            .map_err(|e| Failure::from_error(&e, json))?;
    for note in found.notes.iter().chain(&hand.notes) {
        eprintln!("note: {source}: {note}");
    }
    Ok((hand, files))
}

/// A chain plan (`handplan.chain-plan/2` (or /1), from `handplan grasp`) and its hand rebuilt from it;
/// `None` when the file is another kind of plan.
pub fn read_chain_hand_plan(
    path: &Path,
    json: bool,
) -> Result<
    Option<(
        handplan::plan::chain::ChainPlan,
        handplan::tree::chain_hand::ChainHand,
    )>,
    Failure,
> {
    let Some(plan) = read_chain_plan(path, json)? else {
        return Ok(None);
    };
    Ok(Some(
        plan.with_hand()
            .map_err(|e| Failure::from_error(&e, json))?,
    ))
}

/// A chain plan (`handplan.chain-plan/2` or /1, from `handplan grasp`) read and validated;
/// `None` when the file is another kind of plan.
pub fn read_chain_plan(
    path: &Path,
    json: bool,
) -> Result<Option<handplan::plan::chain::ChainPlan>, Failure> {
    let text = read_text(path, "plan file", json)?;
    if !is_chain_plan(&text) {
        return Ok(None);
    }
    handplan::plan::chain::ChainPlan::from_json_str(&text, &path.display().to_string())
        .map(Some)
        .map_err(|e| Failure::from_error(&e, json))
}

/// Whether a plan file's `format` is a chain plan's.
fn is_chain_plan(text: &str) -> bool {
    serde_json::from_str::<serde_json::Value>(text)
        .ok()
        .and_then(|v| v.get("format").and_then(|f| f.as_str()).map(str::to_string))
        .is_some_and(|f| {
            f == handplan::plan::chain::CHAIN_PLAN_FORMAT
                || f == handplan::plan::chain::CHAIN_PLAN_FORMAT_V1
        })
}

/// A task file read, with its hand and the files they came from (the task file, and the hand
/// file when it names one), which the command must not overwrite.
pub struct LoadedTask {
    /// The task.
    pub task: Task,
    /// Its hand.
    pub hand: Hand,
    /// The arm it is on (the task's `[arm]`); the planner mounts the palm on it.
    pub arm: Option<handplan::arm::Arm>,
    /// The files read.
    pub inputs: Vec<PathBuf>,
}

/// Reads an arm file, or gives the built-in PUMA560 without one.
pub fn load_arm(path: Option<&Path>, json: bool) -> Result<handplan::arm::Arm, Failure> {
    match path {
        None => Ok(handplan::arm::Arm::puma560()),
        Some(path) => {
            let text = read_text(path, "arm file", json)?;
            handplan::arm::Arm::from_toml_str(&text, &path.display().to_string())
                .map_err(|e| Failure::from_error(&e, json))
        }
    }
}

/// Reads a task file and the hand it names (a hand path is relative to the task file's folder).
pub fn load_task(path: &Path, json: bool) -> Result<LoadedTask, Failure> {
    let text = read_text(path, "task file", json)?;
    let task = Task::from_toml_str(&text, &path.display().to_string())
        .map_err(|e| Failure::from_error(&e, json))?;
    let folder = path.parent().unwrap_or(Path::new("."));
    let mut inputs = vec![path.to_path_buf()];
    let hand = match &task.hand {
        HandSource::Builtin(name) if name == "bh4" => Hand::bh4(),
        HandSource::Builtin(name) => {
            return Err(Failure::new(
                "invalid_task",
                format!(
                    "hand `{}` is not built in; give `bh4` or a hand file path",
                    handplan::error::shown(name)
                ),
                json,
            ))
        }
        HandSource::File(file) => {
            let (hand, read) = load_hand_file(&folder.join(file), json)?;
            inputs.extend(read);
            hand
        }
    };
    let arm = match task.arm.as_ref().map(|a| &a.source) {
        None => None,
        Some(handplan::task::ArmSource::Builtin(name)) if name == "puma560" => {
            Some(load_arm(None, json)?)
        }
        Some(handplan::task::ArmSource::Builtin(name)) => {
            return Err(Failure::new(
                "invalid_task",
                format!(
                    "arm `{}` is not built in; give `puma560` or an arm file path",
                    handplan::error::shown(name)
                ),
                json,
            ))
        }
        Some(handplan::task::ArmSource::File(file)) => {
            let path = folder.join(file);
            let arm = load_arm(Some(&path), json)?;
            inputs.push(path);
            Some(arm)
        }
    };
    Ok(LoadedTask {
        task,
        hand,
        arm,
        inputs,
    })
}

/// Reads a plan file into the typed plan and the hand it embeds, validated once for every
/// command that reads plans ([`Plan::from_json_str`]).
pub fn read_typed_plan(path: &Path, json: bool) -> Result<(Plan, Hand), Failure> {
    let text = read_text(path, "plan file", json)?;
    Plan::from_json_str(&text, &path.display().to_string())
        .map_err(|e| Failure::from_error(&e, json))
}
