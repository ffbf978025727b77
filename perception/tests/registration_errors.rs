//! Bad input to the registration pipeline gives clear errors, not panics.

mod support;

use image::{GrayImage, ImageBuffer, Luma};
use nalgebra::Point3;
use perception::candidates::CandidateParams;
use perception::cloud::{CloudError, DepthParams, DepthProjector};
use perception::registration::{ObjectModel, RegistrationError, SegIcp, Symmetry};
use robots::Kinect1Rig;
use scenes::{ObjectClass, ObjectKind, TriMesh};

#[test]
fn an_object_missing_from_the_labels_is_an_empty_crop_error_naming_it() {
    let (frame, truth) = support::render(3, 0, 1, 1).pop().unwrap();
    let projector = DepthProjector::from_rig(&truth.rig);
    let no_labels = GrayImage::new(truth.labels_rgb.width(), truth.labels_rgb.height());
    let crop = projector
        .crop_from_depth_mm(&frame.depth_mm, &no_labels, ObjectClass::Engine.id(), &DepthParams::default())
        .unwrap();
    let model = ObjectModel::for_kind(&ObjectKind::Engine, &CandidateParams::default()).unwrap();
    let e = SegIcp::default().estimate(&crop, &model, None).unwrap_err();
    assert!(matches!(e, RegistrationError::EmptyCrop { .. }));
    assert_eq!(e.to_string(), "crop for \"engine\" is empty");
}

#[test]
fn a_mesh_without_faces_is_an_error_naming_the_object() {
    let mesh = TriMesh::new(vec![Point3::origin(), Point3::new(1.0, 0.0, 0.0)], vec![]);
    let e = ObjectModel::new(
        "broken_part",
        ObjectClass::Engine,
        &mesh,
        Symmetry::None,
        &CandidateParams::default(),
    )
    .unwrap_err();
    assert_eq!(e.to_string(), "model \"broken_part\": mesh \"broken_part\" has no triangles");
}

#[test]
fn nan_depth_names_the_pixel_and_wrong_sizes_are_rejected() {
    let rig = Kinect1Rig::nominal();
    let projector = DepthProjector::from_rig(&rig);
    let (w, h) = (rig.ir.width(), rig.ir.height());
    let mut depth = ImageBuffer::from_pixel(w, h, Luma([1.2f32]));
    depth.put_pixel(17, 42, Luma([f32::NAN]));
    let e = projector.points_from_depth_m(&depth, None, &DepthParams::default()).unwrap_err();
    assert!(matches!(e, CloudError::NonFiniteDepth { u: 17, v: 42, .. }));
    assert!(e.to_string().contains("(u 17, v 42)"), "{e}");
    let small = ImageBuffer::from_pixel(320, 240, Luma([1000u16]));
    let labels = GrayImage::new(rig.rgb.width(), rig.rgb.height());
    let e = projector.crop_from_depth_mm(&small, &labels, 1, &DepthParams::default()).unwrap_err();
    assert!(e.to_string().contains("320x240"), "{e}");
}
