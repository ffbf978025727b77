//! One surfel: a small oriented disc of surface with its confidence, age, colour and label histogram.

/// Label bins kept per surfel: ids `0..MAX_LABELS`, one per `scenes::ObjectClass`; other ids count as
/// unknown. (Each bin is 4 bytes of every surfel, and the map is read whole several times a frame.)
pub const MAX_LABELS: usize = scenes::ObjectClass::ALL.len();
/// Label of a surfel that has never been given one.
pub const NO_LABEL: u8 = u8::MAX;

/// A surfel of the map (ElasticFusion's attributes plus a label histogram). Positions and normals are in
/// the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surfel {
    /// Centre, world frame, metres.
    pub position: [f32; 3],
    /// Disc radius, metres (√2·z/f/|n_z| at the best view so far).
    pub radius: f32,
    /// Unit normal, world frame, pointing out of the surface towards the cameras that saw it.
    pub normal: [f32; 3],
    /// Accumulated measurement weight; stable at `FusionParams::confidence_threshold`.
    pub confidence: f32,
    /// Mean colour, 8-bit RGB (0 when no colour was ever given).
    pub color: [u8; 3],
    /// Most-voted label (argmax of `label_weights`), or [`NO_LABEL`].
    pub label: u8,
    /// Frame number of creation.
    pub init_frame: u32,
    /// Frame number of the last fused measurement.
    pub last_frame: u32,
    /// Accumulated measurement weight per label id (a histogram, halved when it reaches the cap).
    pub label_weights: [f32; MAX_LABELS],
}

impl Surfel {
    /// Share of the label votes held by the current label (0 when unlabelled).
    pub fn label_confidence(&self) -> f32 {
        let total: f32 = self.label_weights.iter().sum();
        if total <= 0.0 || self.label as usize >= MAX_LABELS {
            return 0.0;
        }
        self.label_weights[self.label as usize] / total
    }

    /// Adds a label vote of weight `w`; halves the histogram when its total exceeds `cap` so that old votes
    /// fade but no single frame can flip a well-observed surfel.
    pub fn vote_label(&mut self, label: u8, w: f32, cap: f32) {
        if (label as usize) < MAX_LABELS {
            self.label_weights[label as usize] += w;
            let total: f32 = self.label_weights.iter().sum();
            if total > cap {
                self.label_weights.iter_mut().for_each(|x| *x *= 0.5);
            }
        }
        let mut best = NO_LABEL;
        let mut best_w = 0.0;
        for (i, &x) in self.label_weights.iter().enumerate() {
            if x > best_w {
                best_w = x;
                best = i as u8;
            }
        }
        self.label = best;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_resists_a_minority_of_flips_but_follows_a_real_change() {
        let mut s = Surfel {
            position: [0.0; 3],
            radius: 0.001,
            normal: [0.0, 0.0, 1.0],
            confidence: 0.0,
            color: [0; 3],
            label: NO_LABEL,
            init_frame: 0,
            last_frame: 0,
            label_weights: [0.0; MAX_LABELS],
        };
        for i in 0..100 {
            s.vote_label(if i % 5 == 4 { 3 } else { 1 }, 1.0, 200.0);
            if i > 3 {
                assert_eq!(s.label, 1);
            }
        }
        assert!((s.label_confidence() - 0.8).abs() < 0.05);
        s.vote_label(200, 1.0, 200.0); // unknown id: ignored
        assert_eq!(s.label, 1);
        for _ in 0..300 {
            s.vote_label(2, 1.0, 200.0);
        }
        assert_eq!(s.label, 2);
    }
}
