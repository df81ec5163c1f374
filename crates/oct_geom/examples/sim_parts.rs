//! Times the parts of the forward model.
use oct_geom::speckle::{mix, speckle_db, Stream};
use oct_geom::Needle;
use std::time::Instant;
fn main() {
    let e = 25f64.to_radians();
    let needle = Needle {
        tip_um: [1000.0, 1000.0, 1100.0],
        axis: [e.cos(), 0.0, e.sin()],
        radius_um: 100.0,
        bevel_deg: 90.0,
        bevel_roll_deg: 0.0,
        shaft_length_um: 8000.0,
    };
    let t0 = Instant::now();
    let mesh = needle.mesh().unwrap();
    let t1 = Instant::now();
    let mut hits = 0;
    for i in 0..256 {
        for j in 0..256 {
            if mesh
                .first_hit(i as f64 * 8.0, j as f64 * 8.0, -1e7, 3000.0)
                .is_some()
            {
                hits += 1;
            }
        }
    }
    let t2 = Instant::now();
    let mut acc = 0f32;
    for k in 0..10_000_000u64 {
        acc += speckle_db(mix(1, Stream::Voxel, k));
    }
    let t3 = Instant::now();
    println!(
        "mesh {:.1} ms, 65k rays {:.1} ms ({hits} hits), 10M speckle {:.1} ms ({acc})",
        (t1 - t0).as_secs_f64() * 1e3,
        (t2 - t1).as_secs_f64() * 1e3,
        (t3 - t2).as_secs_f64() * 1e3
    );
}
