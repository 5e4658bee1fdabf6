//! Measurement-file parsing on arbitrary text, for a 6R chain named like the
//! UR10 of tests/data/mocap and a 2-joint chain with a prismatic joint. The
//! first byte picks the layout options. Oracle: what parses is finite and
//! has one reading per chosen marker.
#![no_main]

use libfuzzer_sys::fuzz_target;
use robocal_solver::measurement_file::{read, FileLayout};

const UR10: [(&str, bool); 6] = [
    ("shoulder_pan_joint", false),
    ("shoulder_lift_joint", false),
    ("elbow_joint", false),
    ("wrist_1_joint", false),
    ("wrist_2_joint", false),
    ("wrist_3_joint", false),
];
const SMALL: [(&str, bool); 2] = [("j1", false), ("j2", true)];

fuzz_target!(|data: &[u8]| {
    let Some((&options, rest)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    let layout = FileLayout {
        length_unit_m: if options & 1 == 0 { 1.0 } else { 0.001 },
        angle_unit_rad: if options & 2 == 0 { 1.0 } else { std::f64::consts::PI / 180.0 },
        markers: match (options >> 2) & 3 {
            0 => None,
            1 => Some(vec![1]),
            2 => Some(vec![1, 2]),
            _ => Some(vec![]),
        },
        ignore_extra_columns: options & 16 != 0,
        orientation: options & 32 != 0,
    };
    let joints: &[(&str, bool)] = if options & 64 == 0 { &UR10 } else { &SMALL };
    if let Ok(file) = read(text, joints, &layout) {
        for obs in &file.observations {
            assert_eq!(obs.q.len(), joints.len());
            assert!(obs.q.iter().all(|v| v.is_finite()));
            assert_eq!(obs.readings.len(), file.markers.len());
            for r in &obs.readings {
                assert!(r.position.iter().all(|v| v.is_finite()));
            }
        }
    }
});
