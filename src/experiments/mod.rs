//! The paper's experiments (`dsr exp1`, `dsr exp2`, `dsr exp3`) and what they share: sharding for scale-out,
//! merging shard outputs, and the paper's published numbers.

pub mod shard;
