//! Every kind of event the engine schedules, in one place, and the counters kept per kind.

/// Kind of a scheduled event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum EventKind {
    /// Nothing scheduled (a particle at rest in an empty box).
    None,
    /// Collision of two particles.
    Pair,
    /// Collision with a side wall (face index 0..4: −x, +x, −y, +y).
    Wall,
    /// Collision with the shaken bottom plate.
    Plate,
    /// Collision with the lid (which moves with the container).
    Lid,
    /// The centre crosses a cell face (face index 0..6: −x, +x, −y, +y, −z, +z; 6..12 the same
    /// in the coarse grid), or, with neighbour lists, leaves its list's box (face 12).
    Cell,
    /// A system event: the end of a `run_until` interval (sampling, stage change).
    System,
}

impl EventKind {
    /// Short lower-case name, used in reports and output files.
    pub fn name(self) -> &'static str {
        match self {
            EventKind::None => "none",
            EventKind::Pair => "pair",
            EventKind::Wall => "wall",
            EventKind::Plate => "plate",
            EventKind::Lid => "lid",
            EventKind::Cell => "cell",
            EventKind::System => "system",
        }
    }
}

/// Number of events processed, by kind.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EventCounts {
    /// Particle–particle collisions.
    pub pair: u64,
    /// Side-wall collisions.
    pub wall: u64,
    /// Plate collisions.
    pub plate: u64,
    /// Of the plate collisions, those handled by the resting-contact rule.
    pub plate_resting: u64,
    /// Lid collisions.
    pub lid: u64,
    /// Cell crossings (and, with neighbour lists, box exits).
    pub cell: u64,
    /// Popped events found stale (a partner changed since the prediction) and re-predicted.
    pub stale: u64,
}

impl EventCounts {
    /// Collisions and cell crossings: the events that count towards events per second
    /// (stale re-predictions are not events).
    pub fn total(&self) -> u64 {
        self.collisions() + self.cell
    }

    /// Collisions of every kind (pair, wall, plate, lid): the events that change velocities.
    pub fn collisions(&self) -> u64 {
        self.pair + self.wall + self.plate + self.lid
    }

    /// Names and values, in a fixed order, for output.
    pub fn named(&self) -> [(&'static str, u64); 7] {
        [
            ("pair", self.pair),
            ("wall", self.wall),
            ("plate", self.plate),
            ("plate_resting", self.plate_resting),
            ("lid", self.lid),
            ("cell", self.cell),
            ("stale", self.stale),
        ]
    }
}
