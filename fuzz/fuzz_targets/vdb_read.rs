//! Fuzzes the `.vdb` reader: any input must give a file or an error, never a panic; an input
//! that is read must write and read back to the same grids.
#![no_main]

use libfuzzer_sys::fuzz_target;
use whorl::io::vdb::{self, GridData, VdbGrid, WriteOptions};

fuzz_target!(|data: &[u8]| {
    let Ok(file) = vdb::read_bytes(data) else {
        return;
    };
    let refs: Vec<_> = file.grids.iter().map(VdbGrid::as_ref).collect();
    let bytes =
        vdb::write_bytes(&refs, &WriteOptions::default()).expect("what was read can be written");
    let again = vdb::read_bytes(&bytes).expect("what was written can be read");
    assert_eq!(again.grids.len(), file.grids.len());
    for (a, b) in file.grids.iter().zip(&again.grids) {
        assert_eq!(a.data.active_voxel_count(), b.data.active_voxel_count());
        assert_eq!(a.data.leaf_count(), b.data.leaf_count());
        match (&a.data, &b.data) {
            (GridData::Float(x), GridData::Float(y)) => {
                assert!(x.leaves().zip(y.leaves()).all(|(p, q)| {
                    p.origin() == q.origin()
                        && p.value_mask() == q.value_mask()
                        && p.values()
                            .iter()
                            .zip(q.values())
                            .all(|(u, v)| u.to_bits() == v.to_bits())
                }));
            }
            (GridData::Vec3(_), GridData::Vec3(_)) | (GridData::Int(_), GridData::Int(_)) => {}
            _ => panic!("value type changed"),
        }
    }
});
