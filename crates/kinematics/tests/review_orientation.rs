//! Review: Euler/Kardan conversions at and next to both singular middle angles (0 and π for
//! proper Euler orders, ±π/2 for Kardan orders), and which angle the singular branch zeroes.

use bahn_kinematics::{AxesFrame, RotationSequence};

#[test]
fn singular_branches_round_trip_at_both_singular_middle_angles() {
    let mut worst = 0.0f64;
    for frame in [AxesFrame::Moving, AxesFrame::Fixed] {
        for s in RotationSequence::all(frame) {
            let mids: [f64; 2] = if s.is_proper_euler() {
                [0.0, std::f64::consts::PI]
            } else {
                [std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2]
            };
            for mid in mids {
                for d in [0.0f64, 1e-12, 1e-7] {
                    let b = if mid == 0.0 {
                        d
                    } else {
                        mid - mid.signum() * d
                    };
                    let ang = [0.4, b, -0.2];
                    let r = s.to_matrix(&ang);
                    let a = s.from_matrix(&r, 1e-6);
                    assert!(a.singular, "{s:?} {ang:?}");
                    let e = (s.to_matrix(&a.angles) - r).amax();
                    worst = worst.max(e);
                    // Within the tolerance the reconstruction error is of the order of the margin.
                    assert!(e < 1e-6, "{s:?} {ang:?}: {e:e}");
                    // The documented convention: φ3 = 0, φ1 carries the combination.
                    assert_eq!(a.angles[2], 0.0, "{s:?} {ang:?}: {:?}", a.angles);
                }
            }
        }
    }
    eprintln!("worst reconstruction error next to the singularities: {worst:.1e}");
}
