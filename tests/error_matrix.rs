//! The bad-input matrix: each bad input gives its documented exit code
//! (2 bad input, 1 calibration failed, 3 poor calibration), a message with the words that locate
//! the problem, no panic, and no output left behind.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;
use std::process::Command;

use support::TWO_JOINT_URDF as GOOD_URDF;

fn config(urdf: &str, measurements: &str, extra: &str) -> String {
    format!("robot: {{urdf: {urdf}}}\nparameters: {{identify: [joints.theta]}}\nmeasurements:\n{measurements}\n{extra}")
}

const SIM: &str =
    "  type: position\n  noise: {position: 0.01 mm}\n  source: {simulate: {seed: 1, poses: 10}}";
const FILE: &str =
    "  type: position\n  noise: {position: 0.01 mm}\n  source: {file: {path: m.csv}}";
const GOOD_CSV: &str = "j1,j2,x,y,z\n0.1,0.2,0.3,0.1,0.4\n0.5,-0.2,0.1,0.4,0.3\n-0.4,0.9,0.2,-0.3,0.35\n1.2,0.3,-0.2,0.3,0.3\n-1.0,-0.7,0.1,-0.2,0.5\n";

/// The CSV with a column `t` that is neither a joint nor a marker coordinate.
fn with_extra_column(csv: &str) -> String {
    csv.lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                format!("{l},t\n")
            } else {
                format!("{l},0\n")
            }
        })
        .collect()
}

/// The CSV with a second marker beside the first (its copy).
fn two_markers(csv: &str) -> String {
    csv.lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                "j1,j2,x1,y1,z1,x2,y2,z2\n".to_string()
            } else {
                let xyz: Vec<&str> = l.split(',').skip(2).collect();
                format!("{l},{}\n", xyz.join(","))
            }
        })
        .collect()
}

/// GOOD_CSV's joint values with positions the robot reaches, written in mm.
fn mm_csv() -> String {
    let mut out = String::from("j1,j2,x,y,z\n");
    for (k, q1) in [0.1_f64, 0.5, -0.4, 1.2, -1.0, 2.0].iter().enumerate() {
        let q2 = 0.3 * k as f64 - 0.6;
        // Tip of GOOD_URDF: 0.4 up, then 0.5 along x of link 2.
        let (x, y, z) = (
            0.5 * q1.cos() * q2.cos(),
            0.5 * q1.sin() * q2.cos(),
            0.4 + 0.5 * q2.sin(),
        );
        out += &format!("{q1},{q2},{},{},{}\n", x * 1e3, y * 1e3, z * 1e3);
    }
    out
}

/// GOOD_URDF with a 50 MB comment: far above any real robot description.
fn big_urdf() -> String {
    let pad = 50 * 1024 * 1024 - GOOD_URDF.len() - "<!---->\n".len();
    GOOD_URDF.replacen("<robot", &format!("<!--{}-->\n<robot", "x".repeat(pad)), 1)
}

/// Points that no 2-joint robot of GOOD_URDF's shape reaches from these
/// joint values (a seeded pseudo-random spread of ±0.5 m).
fn random_csv() -> String {
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut out = String::from("j1,j2,x,y,z\n");
    for _ in 0..30 {
        out += &format!(
            "{},{},{},{},{}\n",
            4.0 * next(),
            4.0 * next(),
            next(),
            next(),
            next()
        );
    }
    out
}

/// mm_csv() with its positions in metres, as they should be.
fn mm_csv_as_m() -> String {
    let mut out = String::from("j1,j2,x,y,z\n");
    for line in mm_csv().lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|c| c.parse().unwrap()).collect();
        out += &format!(
            "{},{},{},{},{}\n",
            v[0],
            v[1],
            v[2] * 1e-3,
            v[3] * 1e-3,
            v[4] * 1e-3
        );
    }
    out
}

/// GOOD_URDF with its lengths written in millimetres by mistake.
fn mm_urdf() -> String {
    GOOD_URDF
        .replace("xyz=\"0 0 0.4\"", "xyz=\"0 0 400\"")
        .replace("xyz=\"0.5 0 0\"", "xyz=\"500 0 0\"")
}

struct Case {
    name: &'static str,
    urdf: String,
    config: String,
    csv: Option<String>,
    code: i32,
    words: &'static [&'static str],
}

fn case(
    name: &'static str,
    urdf: &str,
    config: String,
    csv: Option<&str>,
    code: i32,
    words: &'static [&'static str],
) -> Case {
    Case {
        name,
        urdf: urdf.to_string(),
        config,
        csv: csv.map(str::to_string),
        code,
        words,
    }
}

fn urdf_case(name: &'static str, urdf: &str, words: &'static [&'static str]) -> Case {
    case(name, urdf, config("robot.urdf", SIM, ""), None, 2, words)
}

/// Broken URDFs and chains.
#[rustfmt::skip]
fn urdf_cases() -> Vec<Case> {
    let g = GOOD_URDF;
    let sub = |a: &str, b: &str| g.replace(a, b);
    let mut binary = String::from("\u{1}\u{2}");
    binary.push_str(&"\u{0}".repeat(64));
    vec![
        urdf_case("malformed XML", &g.replace("</robot>", ""), &["robot.urdf", "malformed XML"]),
        urdf_case("mismatched tag", &sub("<link name=\"l2\"/>", "<link name=\"l2\">"), &["robot.urdf", "malformed XML", "line"]),
        urdf_case("empty file", "", &["robot.urdf", "no <robot>"]),
        urdf_case("binary garbage", &binary, &["robot.urdf"]),
        urdf_case("not a robot", "<html><body/></html>", &["robot.urdf", "no <robot>", "<html>"]),
        urdf_case("missing child link", &sub("<link name=\"tip\"/>", ""), &["joint 't'", "child link 'tip'"]),
        urdf_case("missing parent link", &sub("<link name=\"base\"/>", ""), &["parent link 'base'"]),
        urdf_case("no child element", &sub("<child link=\"l2\"/>", ""), &["joint 'j2'", "<child"]),
        urdf_case("cycle", &sub("</robot>", "<joint name=\"c\" type=\"fixed\"><parent link=\"tip\"/><child link=\"base\"/></joint></robot>"), &["cycle"]),
        urdf_case("two roots", &sub("</robot>", "<link name=\"stray\"/></robot>"), &["one root", "stray"]),
        urdf_case("two parents", &sub("</robot>", "<joint name=\"p\" type=\"fixed\"><parent link=\"base\"/><child link=\"l2\"/></joint></robot>"), &["'l2' is the child of two joints"]),
        urdf_case("duplicate link", &sub("<link name=\"l1\"/>", "<link name=\"l1\"/><link name=\"l1\"/>"), &["duplicate link name 'l1'"]),
        urdf_case("duplicate joint", &sub("name=\"t\"", "name=\"j1\""), &["duplicate joint name 'j1'"]),
        urdf_case("NaN in origin", &sub("0 0 0.4", "0 NaN 0.4"), &["line 6", "xyz", "NaN"]),
        urdf_case("inf in origin", &sub("0 0 0.4", "0 inf 0.4"), &["line 6", "not finite"]),
        urdf_case("1e300 in origin", &sub("0 0 0.4", "0 1e300 0.4"), &["line 6", "implausibly large"]),
        urdf_case("two numbers in xyz", &sub("0 0 0.4", "0 0.4"), &["line 6", "expected 3 number"]),
        urdf_case("word in rpy", &sub("rpy=\"1.5707963267948966 0 0\"", "rpy=\"pi/2 0 0\""), &["line 6", "rpy", "not a number"]),
        urdf_case("zero axis", &sub("<origin xyz=\"0 0 0.4\" rpy=\"1.5707963267948966 0 0\"/><axis xyz=\"0 0 1\"/>", "<origin xyz=\"0 0 0.4\"/><axis xyz=\"0 0 0\"/>"), &["joint 'j2'", "zero-length axis"]),
        urdf_case("inverted joint limits", &sub("<limit lower=\"-3\" upper=\"3\" effort=\"1\" velocity=\"1\"/></joint>\n  <joint name=\"t\"", "<limit lower=\"3\" upper=\"-3\" effort=\"1\" velocity=\"1\"/></joint>\n  <joint name=\"t\""), &["line 5", "joint 'j2'", "lower limit 3 above its upper limit -3"]),
        urdf_case("xacro substitution", &sub("0 0 0.4", "0 0 ${l}"), &["xacro", "line 6"]),
        urdf_case("xacro element", &sub("</robot>", "<xacro:include filename=\"x\"/></robot>"), &["xacro"]),
        urdf_case("mimic in chain", &sub("<axis xyz=\"0 0 1\"/><limit lower=\"-3\" upper=\"3\" effort=\"1\" velocity=\"1\"/></joint>\n  <joint name=\"t\"", "<axis xyz=\"0 0 1\"/><mimic joint=\"j1\"/><limit lower=\"-3\" upper=\"3\" effort=\"1\" velocity=\"1\"/></joint>\n  <joint name=\"t\""), &["joint 'j2'", "mimics 'j1'"]),
        urdf_case("floating in chain", &sub("name=\"j2\" type=\"revolute\"", "name=\"j2\" type=\"floating\""), &["joint 'j2'", "floating"]),
        urdf_case("unknown joint type", &sub("name=\"j2\" type=\"revolute\"", "name=\"j2\" type=\"helical\""), &["line 5", "unknown joint type"]),
        case("unknown tip link", g, config("robot.urdf", SIM, "").replace("robot: {urdf: robot.urdf}", "robot: {urdf: robot.urdf, tip: hand}"), None, 2, &["unknown link 'hand'"]),
        case("tip above base", g, config("robot.urdf", SIM, "").replace("robot: {urdf: robot.urdf}", "robot: {urdf: robot.urdf, base: tip, tip: l1}"), None, 2, &["is not below base link"]),
    ]
}

/// Configurations that are wrong in themselves.
#[rustfmt::skip]
fn config_cases() -> Vec<Case> {
    let g = GOOD_URDF;
    vec![
        case("unknown key", g, config("robot.urdf", SIM, "colour: red\n"), None, 2, &["c.yaml", "unknown field `colour`"]),
        case("wrong type", g, config("robot.urdf", &SIM.replace("poses: 10", "poses: ten"), ""), None, 2, &["c.yaml", "invalid type"]),
        case("urdf path missing", g, config("nowhere.urdf", SIM, ""), None, 2, &["nowhere.urdf", "cannot read"]),
        case("urdf path is a folder", g, config(".", SIM, ""), None, 2, &["cannot read"]),
        case("unknown parameter id", g, config("robot.urdf", SIM, "").replace("[joints.theta]", "[j3.theta]"), None, 2, &["unknown parameter id 'j3.theta'"]),
        case("unknown parameter field", g, config("robot.urdf", SIM, "").replace("[joints.theta]", "[j1.length]"), None, 2, &["'length'"]),
        case("two sources", g, config("robot.urdf", &SIM.replace("source: {simulate: {seed: 1, poses: 10}}", "source: {simulate: {seed: 1, poses: 10}, file: {path: m.csv}}"), ""), None, 2, &["exactly one of"]),
        case("two validations", g, config("robot.urdf", SIM, "validation: {loo: true, kfold: 3}\n"), None, 2, &["validation", "exactly one"]),
        case("kfold of one", g, config("robot.urdf", SIM, "validation: {kfold: 1}\n"), None, 2, &["validation.kfold: must be at least 2"]),
        case("zero noise", g, config("robot.urdf", &SIM.replace("0.01 mm", "0 mm"), ""), None, 2, &["must be positive"]),
        case("negative noise", g, config("robot.urdf", &SIM.replace("0.01 mm", "-1 mm"), ""), None, 2, &["must be positive"]),
        case("noise in the wrong unit", g, config("robot.urdf", &SIM.replace("0.01 mm", "0.01 deg"), ""), None, 2, &["expected a length"]),
        case("poses and poses_file", g, config("robot.urdf", &SIM.replace("poses: 10", "poses: 10, poses_file: m.csv"), ""), Some("j1,j2\n0,0\n"), 2, &["c.yaml", "measurements.source.simulate", "not both"]),
        case("neither poses nor poses_file", g, config("robot.urdf", &SIM.replace("poses: 10", "validation_poses: 10"), ""), None, 2, &["c.yaml", "give `poses`", "poses_file"]),
        case("poses_file with batches", g, config("robot.urdf", &SIM.replace("poses: 10", "poses_file: m.csv, batches: 3"), ""), Some("j1,j2\n0,0\n"), 2, &["c.yaml", "simulate.batches", "one batch"]),
        case("poses_file outside the limits", g, config("robot.urdf", &SIM.replace("poses: 10", "poses_file: m.csv"), ""), Some("j1,j2\n0,0\n0,3.5\n"), 2, &["m.csv", "line 3", "joint 'j2' = 3.5 rad", "outside its URDF limits"]),
        case("poses_file without a joint", g, config("robot.urdf", &SIM.replace("poses: 10", "poses_file: m.csv"), ""), Some("j1\n0\n"), 2, &["m.csv", "no column for joint 'j2'"]),
        case("poses_file missing", g, config("robot.urdf", &SIM.replace("poses: 10", "poses_file: none.csv"), ""), None, 2, &["none.csv", "cannot read", "poses_file"]),
        case("zero poses", g, config("robot.urdf", &SIM.replace("poses: 10", "poses: 0"), ""), None, 2, &["at least 1"]),
        case("pose data without orientation noise", g, config("robot.urdf", &SIM.replace("type: position", "type: pose"), ""), None, 2, &["noise.orientation: is required"]),
        case("report and URDF with one name", g, config("robot.urdf", SIM, "output: {report: out.txt, urdf: out.txt}\n"), None, 2, &["c.yaml", "output.urdf", "two outputs", "out.txt"]),
        case("report named like the manifest", g, config("robot.urdf", SIM, "output: {report: .robocal-manifest.json}\n"), None, 2, &["c.yaml", "output.report", "reserved for robocal's own files"]),
        case("rank tolerance of 2", g, config("robot.urdf", SIM, "solver: {rank_tolerance: 2}\n"), None, 2, &["solver.rank_tolerance", "below 1"]),
        case("zero iterations", g, config("robot.urdf", SIM, "solver: {max_iterations: 0}\n"), None, 2, &["max_iterations"]),
        case("negative tolerance", g, config("robot.urdf", SIM, "solver: {tolerance: -1}\n"), None, 2, &["solver.tolerance: must be a positive"]),
    ]
}

/// Measurement files that cannot be read as written.
#[rustfmt::skip]
fn measurement_cases() -> Vec<Case> {
    let g = GOOD_URDF;
    vec![
        case("missing joint column", g, config("robot.urdf", FILE, ""), Some(&GOOD_CSV.replace("j2,", "jx,")), 2, &["m.csv", "no column for joint 'j2'"]),
        case("NaN measurement", g, config("robot.urdf", FILE, ""), Some(&GOOD_CSV.replace("0.3,0.1,0.4", "0.3,NaN,0.4")), 2, &["m.csv", "line 2", "'y'"]),
        case("non-numeric cell", g, config("robot.urdf", FILE, ""), Some(&GOOD_CSV.replace("0.3,0.1,0.4", "0.3,abc,0.4")), 2, &["m.csv", "line 2", "\"abc\""]),
        case("empty measurement file", g, config("robot.urdf", FILE, ""), Some(""), 2, &["m.csv", "empty"]),
        case("header only", g, config("robot.urdf", FILE, ""), Some("j1,j2,x,y,z\n"), 2, &["m.csv", "no data rows"]),
        case("ragged row", g, config("robot.urdf", FILE, ""), Some(&(GOOD_CSV.to_string() + "0.1,0.2,0.3\n")), 2, &["m.csv", "line 7", "3 values"]),
        case("semicolon-separated file", g, config("robot.urdf", FILE, ""), Some(&GOOD_CSV.replace(',', ";")), 2, &["m.csv", "line 1", "separated by ';'"]),
        case("too many simulated poses", g, config("robot.urdf", &SIM.replace("poses: 10", "poses: 100000000000"), ""), None, 2, &["c.yaml", "at most 1000000"]),
        case("too many iterations", g, config("robot.urdf", SIM, "solver: {max_iterations: 100000000000}\n"), None, 2, &["solver.max_iterations", "10000"]),
        case("implausibly large deviation", g, config("robot.urdf", &SIM.replace("seed: 1,", "seed: 1, deviations: {j1.theta: 1e30 rad},"), ""), None, 2, &["j1.theta", "implausibly large"]),
        case("more folds than poses", g, config("robot.urdf", SIM, "validation: {kfold: 11}\n"), None, 2, &["validation.kfold", "11 folds for 10 poses"]),
        case("duplicate header", g, config("robot.urdf", FILE, ""), Some(&GOOD_CSV.replace("j1,j2,x,y,z", "j1,j2,x,x,z")), 2, &["m.csv", "'x' appears twice"]),
        case("extra column", g, config("robot.urdf", FILE, ""), Some(&with_extra_column(GOOD_CSV)), 2, &["m.csv", "column 't'", "ignore_extra_columns"]),
        case("fewer equations than parameters", g, config("robot.urdf", FILE, "").replace("[joints.theta]", "[joints]"), Some(&GOOD_CSV.lines().take(2).collect::<Vec<_>>().join("\n")), 2, &["equations", "parameters"]),
        case("millimetres read as metres", g, config("robot.urdf", FILE, ""), Some(&mm_csv()), 2, &["m.csv", "length unit", "units.length"]),
    ]
}

/// Inputs too large, mis-scaled or numerically hopeless.
#[rustfmt::skip]
fn numerical_cases() -> Vec<Case> {
    let g = GOOD_URDF;
    vec![
        case("50 MB URDF", &big_urdf(), config("robot.urdf", SIM, ""), None, 2, &["robot.urdf", "52428800 bytes", "more than the"]),
        case("joint outside limits (joint_limits: error)", g, config("robot.urdf", &FILE.replace("path: m.csv", "path: m.csv, joint_limits: error"), ""), Some(&GOOD_CSV.replace("1.2,0.3,", "3.2,0.3,")), 2, &["m.csv", "line 5", "joint 'j1'", "3.2000 rad", "outside its URDF limits [-3.0000, 3.0000] rad"]),
        case("unknown joint_limits policy", g, config("robot.urdf", &FILE.replace("path: m.csv", "path: m.csv, joint_limits: maybe"), ""), Some(GOOD_CSV), 2, &["c.yaml", "joint_limits", "unknown variant `maybe`"]),
        case("empty marker list", g, config("robot.urdf", &FILE.replace("path: m.csv", "path: m.csv, markers: []"), ""), Some(GOOD_CSV), 2, &["c.yaml", "measurements.source.file.markers", "name each marker"]),
        case("marker listed twice", g, config("robot.urdf", &FILE.replace("path: m.csv", "path: m.csv, markers: [1, 1]"), ""), Some(GOOD_CSV), 2, &["c.yaml", "measurements.source.file.markers", "[1, 1]"]),
        case("known frames with two markers", g, config("robot.urdf", &FILE.replace("type: position", "type: position\n  frames: known"), ""), Some(&two_markers(GOOD_CSV)), 2, &["c.yaml", "measurements.frames", "markers [1, 2]", "frames: estimate"]),
        case("negative paper tolerance", g, config("robot.urdf", SIM, "solver: {paper_tolerance: -0.01}\n"), None, 2, &["c.yaml", "solver.paper_tolerance", "positive"]),
        case("frame guess with known frames", g, config("robot.urdf", &SIM.replace("type: position", "type: position\n  frame_guess: {xyz: 0 0 0, rpy: 0 0 0}"), ""), None, 2, &["c.yaml", "measurements.frame_guess", "frames are known"]),
        case("noise of 1e-200 m", g, config("robot.urdf", &SIM.replace("0.01 mm", "1e-200"), ""), None, 2, &["c.yaml", "measurements.noise.position", "implausibly small"]),
        case("a point of two numbers", g, config("robot.urdf", &SIM.replace("type: position", "type: position\n  point: 0 0 mm"), ""), None, 2, &["c.yaml", "measurements.point", "3 components", "line 5"]),
        case("angles in rad read as degrees", g, config("robot.urdf", &FILE.replace("path: m.csv", "path: m.csv, units: {angle: deg}"), ""), Some(&mm_csv_as_m()), 2, &["m.csv", "units.angle: rad"]),
        case("YAML nested 100 000 deep", g, format!("{}x: {}{}\n", config("robot.urdf", SIM, ""), "[".repeat(100_000), "]".repeat(100_000)), None, 2, &["c.yaml", "nested", "deeper than"]),
        case("a header of a million columns", g, config("robot.urdf", FILE, ""), Some(&format!("j1,j2,x,y,z,{}\n", (0..1_000_000).map(|i| format!("c{i}")).collect::<Vec<_>>().join(","))), 2, &["m.csv", "line 1", "more than the 10000 accepted"]),
        case("holdout fraction of 1.5", g, config("robot.urdf", SIM, "validation: {holdout: 1.5}\n"), None, 2, &["validation.holdout", "1.5"]),
        case("validation file with a simulation", g, config("robot.urdf", SIM, "validation: {file: m.csv}\n"), Some(GOOD_CSV), 2, &["validation.file", "file source"]),
        case("metres read as millimetres", g, config("robot.urdf", &FILE.replace("path: m.csv", "path: m.csv, units: {length: mm}"), ""), Some(&mm_csv_as_m()), 2, &["m.csv", "length unit is probably not mm (m?)", "units.length"]),
        case("URDF written in millimetres", &mm_urdf(), config("robot.urdf", FILE, ""), Some(&mm_csv_as_m()), 2, &["m.csv", "URDF is probably written in millimetres", "900.0 m"]),
        case("all poses identical", g, config("robot.urdf", FILE, ""), Some(&format!("j1,j2,x,y,z\n{}", "0.1,0.2,0.3,0.1,0.4\n".repeat(8))), 1, &["c.yaml", "same joint values"]),
        case("rank 0", g, config("robot.urdf", &SIM.replace("type: position", "type: position\n  frames: known"), "").replace("[joints.theta]", "[tool.rx]"), None, 1, &["rank 0", "tool.rx"]),
        case("a parameter with no effect", g, config("robot.urdf", &SIM.replace("type: position", "type: position\n  frames: known"), "solver: {select: strict}\n").replace("[joints.theta]", "[joints.theta, tool.rx]"), None, 1, &["select: strict", "tool.rx"]),
    ]
}

/// Priors and model selection that cannot hold, and the last numerical cases.
#[rustfmt::skip]
fn prior_cases() -> Vec<Case> {
    let g = GOOD_URDF;
    vec![
        case("diverging solve: data of another robot", g, config("robot.urdf", FILE, ""), Some(&random_csv()), 3, &["c.yaml", "poor calibration", "does not reach the declared noise", "--allow-poor"]),
        case("not converged within the iteration cap", g, config("robot.urdf", &SIM.replace("seed: 1,", "seed: 1, deviations: {j1.theta: 20 mrad, j2.theta: -30 mrad},"), "solver: {max_iterations: 1}\n"), None, 3, &["poor calibration", "did not converge within solver.max_iterations (1)"]),
        case("unmodelled error above the noise", g, config("robot.urdf", &SIM.replace("seed: 1,", "seed: 1, deviations: {j2.a: 2 mm},"), ""), None, 3, &["poor calibration", "does not reach the declared noise", "measurements.noise"]),
        case("model selection keeps nothing", g, config("robot.urdf", &SIM.replace("type: position", "type: position\n  frames: known").replace("poses: 10", "poses: 200"), "").replace("{identify: [joints.theta]}", "{identify: [joints.theta], select_model: bic-forward}"), None, 1, &["c.yaml", "calibration failed", "kept none of the parameters"]),
        case("prior with bic-forward", g, config("robot.urdf", SIM, "").replace("{identify: [joints.theta]}", "{identify: [joints.theta], select_model: bic-forward, prior: empirical}"), None, 2, &["c.yaml", "parameters.prior", "select_model: bic-forward"]),
        case("prior word misspelt", g, config("robot.urdf", SIM, "").replace("{identify: [joints.theta]}", "{identify: [joints.theta], prior: empirica}"), None, 2, &["c.yaml", "prior", "empirica"]),
        case("prior unknown key", g, config("robot.urdf", SIM, "").replace("{identify: [joints.theta]}", "{identify: [joints.theta], prior: {lenght: 1 mm}}"), None, 2, &["c.yaml", "lenght"]),
        case("prior σ negative", g, config("robot.urdf", SIM, "").replace("{identify: [joints.theta]}", "{identify: [joints.theta], prior: {angle: -1 mrad}}"), None, 2, &["c.yaml", "parameters.prior.angle", "positive"]),
        case("prior σ of the wrong dimension", g, config("robot.urdf", SIM, "").replace("{identify: [joints.theta]}", "{identify: [joints.theta], prior: {angle: 1 mm}}"), None, 2, &["c.yaml", "parameters.prior.angle"]),
        case("prior on a parameter not identified", g, config("robot.urdf", SIM, "").replace("{identify: [joints.theta]}", "{identify: [joints.theta], prior: {parameters: {j2.a: 1 mm}}}"), None, 2, &["c.yaml", "parameters.prior.parameters.j2.a", "not among the parameters identified"]),
        case("prior on the measurement frame", g, config("robot.urdf", SIM, "").replace("{identify: [joints.theta]}", "{identify: [joints.theta], prior: {parameters: {frame.x: 1 mm}}}"), None, 2, &["c.yaml", "parameters.prior.parameters.frame.x", "no prior"]),
        case("prior with no σ", g, config("robot.urdf", SIM, "").replace("{identify: [joints.theta]}", "{identify: [joints.theta], prior: {mean: nominal}}"), None, 2, &["c.yaml", "parameters.prior", "gives no σ"]),
        case("prior mean from a missing report", g, config("robot.urdf", SIM, "").replace("{identify: [joints.theta]}", "{identify: [joints.theta], prior: {angle: 1 mrad, mean: old/report.json}}"), None, 2, &["c.yaml", "parameters.prior.mean", "report.json"]),
        case("prior with cv", g, config("robot.urdf", SIM, "").replace("{identify: [joints.theta]}", "{identify: [joints.theta], select_model: cv, prior: empirical}"), None, 2, &["c.yaml", "parameters.prior", "select_model: cv"]),
        case("prior with a robust loss", g, config("robot.urdf", SIM, "solver: {robust: {loss: huber, scale: 2}}\n").replace("{identify: [joints.theta]}", "{identify: [joints.theta], prior: empirical}"), None, 2, &["c.yaml", "parameters.prior", "solver.robust"]),
        case("prior σ far below the expected size", g, config("robot.urdf", SIM, "").replace("{identify: [joints.theta]}", "{identify: [joints.theta], prior: {angle: 1e-9 rad}}"), None, 2, &["c.yaml", "parameters.prior.angle", "expected deviation size"]),
        case("prior σ without a unit, meant in mrad", g, config("robot.urdf", SIM, "").replace("{identify: [joints.theta]}", "{identify: [joints.theta], prior: {angle: 5}}"), None, 2, &["c.yaml", "parameters.prior.angle", "a number without a unit is in rad"]),
        case("prior per-id empirical", g, config("robot.urdf", SIM, "").replace("{identify: [joints.theta]}", "{identify: [joints.theta], prior: {parameters: {j1.theta: empirical}}}"), None, 2, &["c.yaml", "parameters.prior.parameters.j1.theta", "declared"]),
        case("prior penalising none identified", g, config("robot.urdf", SIM, "").replace("{identify: [joints.theta]}", "{identify: [joints.theta], prior: {length: 1 mm}}"), None, 2, &["c.yaml", "parameters.prior", "penalises none"]),
        case("prior id given twice", g, config("robot.urdf", SIM, "").replace("{identify: [joints.theta]}", "{identify: [joints.theta], prior: {parameters: {j1.theta: 1 mrad, j1.theta: 2 mrad}}}"), None, 2, &["c.yaml", "j1.theta", "given twice"]),
        case("strict with redundancy", g, config("robot.urdf", &SIM.replace("type: position", "type: position\n  frames: known"), "solver: {select: strict}\n").replace("[joints.theta]", "[joints.theta, base.rz]"), None, 1, &["select: strict", "base.rz"]),
    ]
}

/// Every case of the matrix.
fn cases() -> Vec<Case> {
    let mut all = urdf_cases();
    all.extend(config_cases());
    all.extend(measurement_cases());
    all.extend(numerical_cases());
    all.extend(prior_cases());
    all
}

#[test]
fn every_bad_input_fails_clearly_and_leaves_nothing() {
    let all = cases();
    assert!(all.len() >= 40, "{} cases", all.len());
    let mut missing = Vec::new();
    for c in all {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::write(d.join("robot.urdf"), &c.urdf).unwrap();
        std::fs::write(d.join("c.yaml"), &c.config).unwrap();
        if let Some(csv) = &c.csv {
            std::fs::write(d.join("m.csv"), csv).unwrap();
        }
        let out_dir = d.join("out");
        let out = Command::new(env!("CARGO_BIN_EXE_robocal"))
            .args([
                "run",
                d.join("c.yaml").to_str().unwrap(),
                "--out",
                out_dir.to_str().unwrap(),
            ])
            .current_dir(d)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(c.code),
            "{}: exit {:?}\n{err}",
            c.name,
            out.status.code()
        );
        assert!(
            !err.contains("panicked") && !err.contains("RUST_BACKTRACE"),
            "{}: {err}",
            c.name
        );
        for w in c.words {
            if !err.contains(w) {
                missing.push(format!("{}: expected '{w}' in: {err}", c.name));
            }
        }
        if c.code == 3 {
            // A poor calibration writes its report (which says why), not the URDF.
            let report: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(out_dir.join("report.json")).unwrap(),
            )
            .unwrap();
            assert_eq!(report["quality"]["poor"], true, "{}", c.name);
            assert!(report["outputs"]["report"].is_string(), "{}", c.name);
            assert!(report["outputs"]["calibrated_urdf"].is_null(), "{}", c.name);
            assert!(!out_dir.join("r_calibrated.urdf").exists(), "{}", c.name);
        } else {
            assert!(!out_dir.exists(), "{}: output left behind", c.name);
        }
        // Inputs untouched.
        assert_eq!(
            std::fs::read_to_string(d.join("robot.urdf")).unwrap(),
            c.urdf,
            "{}",
            c.name
        );
    }
    assert!(missing.is_empty(), "{}", missing.join("\n"));
}
