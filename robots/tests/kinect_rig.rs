//! The Kinect1 rig agrees with the URDF and its perturbed devices are deterministic and bounded.

use nalgebra::Vector3;
use robots::kinect::*;
use robots::models::{self, names};
use robots::Kinect1Rig;

#[test]
fn rig_extrinsics_equal_the_urdf_frames() {
    let head = models::torso_head();
    let mut rng_q = head.mid_q();
    for (pan, tilt) in [(0.0, 0.0), (0.7, -0.6), (-2.0, 0.4)] {
        rng_q[0] = pan;
        rng_q[1] = tilt;
        let ir = head.link_id(names::KINECT_IR).unwrap();
        let rgb = head.link_id(names::KINECT_RGB).unwrap();
        let proj = head.link_id(names::KINECT_PROJECTOR).unwrap();
        let rig = Kinect1Rig::nominal();
        for (t_urdf, t_rig) in [
            (head.relative_pose(&rng_q, ir, rgb), rig.t_ir_rgb),
            (head.relative_pose(&rng_q, ir, proj), rig.t_ir_projector),
        ] {
            assert!(
                (t_urdf.translation.vector - t_rig.translation.vector).norm() < 1e-12,
                "{t_urdf} vs {t_rig}"
            );
            assert!(t_urdf.rotation.angle_to(&t_rig.rotation) < 1e-12);
        }
    }
    // Layout: RGB 2.5 cm and projector 7.5 cm from the IR camera, on the same side.
    let rig = Kinect1Rig::nominal();
    assert!((rig.t_ir_rgb.translation.vector - Vector3::new(0.025, 0.0, 0.0)).norm() < 1e-15);
    assert!((rig.t_ir_projector.translation.vector - Vector3::new(0.075, 0.0, 0.0)).norm() < 1e-15);
    assert_eq!((rig.min_range_m, rig.max_range_m), (0.5, 4.0));
}

#[test]
fn perturbed_is_deterministic_per_seed() {
    let n = Kinect1Rig::nominal();
    assert_eq!(n.perturbed(3), n.perturbed(3));
    assert_ne!(n.perturbed(3), n.perturbed(4));
}

#[test]
fn perturbed_stays_within_the_stated_bounds_and_moves() {
    let n = Kinect1Rig::nominal();
    let (mut max_f, mut max_t, mut max_r) = (0.0f64, 0.0f64, 0.0f64);
    for seed in 0..200 {
        let p = n.perturbed(seed);
        for (a, b) in [(&p.ir, &n.ir), (&p.rgb, &n.rgb)] {
            let (ai, bi) = (&a.intrinsics, &b.intrinsics);
            assert_eq!((ai.width, ai.height), (bi.width, bi.height));
            for d in [ai.fx - bi.fx, ai.fy - bi.fy] {
                assert!(d.abs() <= PERTURB_MAX_FOCAL_PX);
                max_f = max_f.max(d.abs());
            }
            assert!((ai.cx - bi.cx).abs() <= PERTURB_MAX_CENTRE_PX);
            assert!((ai.cy - bi.cy).abs() <= PERTURB_MAX_CENTRE_PX);
            let (ad, bd) = (&a.distortion, &b.distortion);
            assert!((ad.k1 - bd.k1).abs() <= PERTURB_MAX_K1);
            assert!((ad.k2 - bd.k2).abs() <= PERTURB_MAX_K2);
            assert!((ad.p1 - bd.p1).abs() <= PERTURB_MAX_P && (ad.p2 - bd.p2).abs() <= PERTURB_MAX_P);
            assert_eq!(ad.k3, bd.k3);
        }
        let dt = p.t_ir_rgb.translation.vector - n.t_ir_rgb.translation.vector;
        assert!(dt.amax() <= PERTURB_MAX_TRANSLATION_M);
        max_t = max_t.max(dt.amax());
        let angle = p.t_ir_rgb.rotation.angle_to(&n.t_ir_rgb.rotation);
        assert!(angle <= 3f64.sqrt() * PERTURB_MAX_ROTATION_RAD + 1e-12);
        max_r = max_r.max(angle);
        let dp = p.t_ir_projector.translation.vector - n.t_ir_projector.translation.vector;
        assert!(dp.amax() <= PERTURB_MAX_PROJECTOR_M);
        // Even the perturbed lenses stay invertible out to the image corners.
        for cam in [p.ir, p.rgb] {
            for (u, v) in [(-0.5, -0.5), (639.5, -0.5), (-0.5, 479.5), (639.5, 479.5)] {
                let px = nalgebra::Point2::new(u, v);
                let back = cam.project(&cam.unproject(px, 1.0)).unwrap();
                assert!((back - px).norm() < 1e-3, "seed {seed}: {px} -> {back}");
            }
        }
    }
    // The deviations are real: over 200 seeds they come near their bounds.
    assert!(max_f > 0.9 * PERTURB_MAX_FOCAL_PX, "{max_f}");
    assert!(max_t > 0.9 * PERTURB_MAX_TRANSLATION_M, "{max_t}");
    assert!(max_r > PERTURB_MAX_ROTATION_RAD, "{max_r}");
}

#[test]
fn rig_serde_round_trip() {
    let p = Kinect1Rig::nominal().perturbed(9);
    let back: Kinect1Rig = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
    assert_eq!(back, p);
}
