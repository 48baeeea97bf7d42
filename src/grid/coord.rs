//! Index-space coordinates, node sizes and the in-node offsets of OpenVDB's 5-4-3 tree.
//!
//! Every offset here is exactly OpenVDB's: z varies fastest. Origins are found by flooring
//! in two's complement (`x & !(dim - 1)`), so negative coordinates need no special case.

use glam::IVec3;

/// An index-space voxel coordinate. Voxel `(i, j, k)` is a point of the integer lattice.
pub type Coord = IVec3;

/// log2 of the leaf edge in voxels.
pub const LEAF_LOG2: i32 = 3;
/// Edge of a leaf in voxels (8).
pub const LEAF_DIM: i32 = 1 << LEAF_LOG2;
/// Voxels in a leaf (512).
pub const LEAF_SIZE: usize = 1 << (3 * LEAF_LOG2);

/// log2 of the edge of an internal-16³ node in children (16 leaves along each axis).
pub const INTERNAL16_LOG2: i32 = 4;
/// Edge of an internal-16³ node in voxels (128).
pub const INTERNAL16_DIM: i32 = LEAF_DIM << INTERNAL16_LOG2;
/// Slots of an internal-16³ node (4096).
pub const INTERNAL16_SIZE: usize = 1 << (3 * INTERNAL16_LOG2);

/// log2 of the edge of an internal-32³ node in children (32 internal-16³ nodes per axis).
pub const INTERNAL32_LOG2: i32 = 5;
/// Edge of an internal-32³ node (a root child) in voxels (4096).
pub const INTERNAL32_DIM: i32 = INTERNAL16_DIM << INTERNAL32_LOG2;
/// Slots of an internal-32³ node (32768).
pub const INTERNAL32_SIZE: usize = 1 << (3 * INTERNAL32_LOG2);

/// Origin of the leaf holding `ijk` (a multiple of 8 on each axis).
#[inline]
pub fn leaf_origin(ijk: IVec3) -> IVec3 {
    ijk & !(LEAF_DIM - 1)
}

/// Origin of the internal-16³ node holding `ijk` (a multiple of 128 on each axis).
#[inline]
pub fn internal16_origin(ijk: IVec3) -> IVec3 {
    ijk & !(INTERNAL16_DIM - 1)
}

/// Origin of the internal-32³ node (root child) holding `ijk` (a multiple of 4096).
#[inline]
pub fn internal32_origin(ijk: IVec3) -> IVec3 {
    ijk & !(INTERNAL32_DIM - 1)
}

/// Offset of `ijk` inside its leaf: `(x&7)<<6 | (y&7)<<3 | (z&7)`.
#[inline]
pub fn leaf_offset(ijk: IVec3) -> usize {
    (((ijk.x & 7) << 6) | ((ijk.y & 7) << 3) | (ijk.z & 7)) as usize
}

/// Slot of `ijk` inside its internal-16³ node:
/// `((x&127)>>3)<<8 | ((y&127)>>3)<<4 | ((z&127)>>3)`.
#[inline]
pub fn internal16_offset(ijk: IVec3) -> usize {
    ((((ijk.x & 127) >> 3) << 8) | (((ijk.y & 127) >> 3) << 4) | ((ijk.z & 127) >> 3)) as usize
}

/// Slot of `ijk` inside its internal-32³ node:
/// `((x&4095)>>7)<<10 | ((y&4095)>>7)<<5 | ((z&4095)>>7)`.
#[inline]
pub fn internal32_offset(ijk: IVec3) -> usize {
    ((((ijk.x & 4095) >> 7) << 10) | (((ijk.y & 4095) >> 7) << 5) | ((ijk.z & 4095) >> 7)) as usize
}

/// Voxel position, relative to the leaf origin, of leaf offset `offset` (each axis in 0..8).
#[inline]
pub fn leaf_offset_to_local(offset: usize) -> IVec3 {
    let o = offset as i32;
    IVec3::new((o >> 6) & 7, (o >> 3) & 7, o & 7)
}

/// Position, relative to the node origin and in voxels, of the child or tile in slot `slot`
/// of an internal-16³ node (each axis a multiple of 8 in 0..128).
#[inline]
pub fn internal16_slot_to_local(slot: usize) -> IVec3 {
    let s = slot as i32;
    IVec3::new((s >> 8) & 15, (s >> 4) & 15, s & 15) * LEAF_DIM
}

/// Position, relative to the node origin and in voxels, of the child or tile in slot `slot`
/// of an internal-32³ node (each axis a multiple of 128 in 0..4096).
#[inline]
pub fn internal32_slot_to_local(slot: usize) -> IVec3 {
    let s = slot as i32;
    IVec3::new((s >> 10) & 31, (s >> 5) & 31, s & 31) * INTERNAL16_DIM
}

/// The three levels a tile can live at, named by the edge of the cube it covers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TileLevel {
    /// A tile in an internal-16³ node, standing for one 8³ leaf.
    Tile8,
    /// A tile in an internal-32³ node, standing for one 128³ internal-16³ node.
    Tile128,
    /// A root tile, standing for one 4096³ internal-32³ node.
    Tile4096,
}

impl TileLevel {
    /// All levels, finest first.
    pub const ALL: [TileLevel; 3] = [TileLevel::Tile8, TileLevel::Tile128, TileLevel::Tile4096];

    /// Edge of the tile in voxels: 8, 128 or 4096.
    #[inline]
    pub const fn dim(self) -> i32 {
        match self {
            TileLevel::Tile8 => LEAF_DIM,
            TileLevel::Tile128 => INTERNAL16_DIM,
            TileLevel::Tile4096 => INTERNAL32_DIM,
        }
    }

    /// Voxels covered by one tile: 8³, 128³ or 4096³.
    #[inline]
    pub const fn voxel_count(self) -> u64 {
        let d = self.dim() as u64;
        d * d * d
    }

    /// Origin of the tile of this level that holds `ijk`.
    #[inline]
    pub fn origin(self, ijk: IVec3) -> IVec3 {
        ijk & !(self.dim() - 1)
    }
}
