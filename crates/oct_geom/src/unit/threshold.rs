//! Unit tests of the subsample of A-scans the statistics are read from.

use super::*;

#[test]
fn tiles_along_the_fast_axis_stop_at_the_field_edge() {
    // x fastest, 20 x 20 x 3, every sample unique: about 64 A-scans asked is 4 tiles of up
    // to 16 A-scans, started 10 apart at 5 and 15 along x and y; a tile from x = 15 holds
    // the 5 A-scans to the edge (x = 15..19), not 16 running on into the next row
    let (nx, ny, nz) = (20, 20, 3);
    let v: Vec<f32> = (0..nx * ny * nz)
        .map(|k| {
            let (i, j, z) = (k % nx, (k / nx) % ny, k / (nx * ny));
            (i * 100 + j + 10_000 * z) as f32
        })
        .collect();
    let view = VolumeView::new(&v, [nx, ny, nz], [1, nx, nx * ny], [8.0, 8.0, 4.0]).unwrap();
    let (sample, n) = sample_ascans(&view, 64);
    let mut want = Vec::new();
    let mut scratch = Vec::new();
    for i in [5, 15] {
        for j in [5, 15] {
            for m in 0..16.min(nx - i) {
                want.extend_from_slice(view.ascan(i + m, j, &mut scratch));
            }
        }
    }
    assert_eq!(n, 40);
    assert_eq!(sample, want);
}
