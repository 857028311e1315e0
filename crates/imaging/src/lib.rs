//! Synthetic imaging of sphere packings and the paper's particle counter (filled by issue 4).
//! Knows no physics types: plain spheres and a camera go in.
#![deny(missing_docs)]
