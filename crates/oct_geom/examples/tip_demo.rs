//! Renders a few needle poses, extracts the tips and prints errors and timings.
use oct_geom::{extract_tip, simulate, Needle, ScanModel, TipOptions, VolumeView};
use std::time::Instant;

fn main() {
    let shape = [256, 256, 512];
    let vox = [8.0, 8.0, 4.0];
    for (k, (elev, az, r)) in [
        (25.0f64, 30.0f64, 100.0),
        (15.0, 80.0, 60.0),
        (40.0, 200.0, 250.0),
        (30.0, 0.0, 150.0),
    ]
    .iter()
    .enumerate()
    {
        let (e, a) = (elev.to_radians(), az.to_radians());
        let axis = [e.cos() * a.cos(), e.cos() * a.sin(), e.sin()];
        let tip = [1000.0, 1000.0, 1100.0];
        let needle = Needle {
            tip_um: tip,
            axis,
            radius_um: *r,
            bevel_deg: 90.0,
            bevel_roll_deg: 0.0,
            shaft_length_um: 8000.0,
            shaft_radius_um: 0.0,
            free_length_um: 8000.0,
        };
        let mut model = ScanModel::new(shape, vox, k as u64);
        model.tissue.surface_um = 1250.0;
        let t0 = Instant::now();
        let vol = simulate(&needle, &model).unwrap();
        let t1 = Instant::now();
        let view = VolumeView::c_order(&vol, shape, vox).unwrap();
        let res = extract_tip(&view, &TipOptions::default());
        let t2 = Instant::now();
        match res {
            Ok(t) => {
                let err = ((t.tip_um[0] - tip[0]).powi(2)
                    + (t.tip_um[1] - tip[1]).powi(2)
                    + (t.tip_um[2] - tip[2]).powi(2))
                .sqrt();
                let dot = t.axis[0] * axis[0] + t.axis[1] * axis[1] + t.axis[2] * axis[2];
                println!("sim {:.0} ms, extract {:.0} ms: tip err {:.2} µm, axis {:.3}°, radius {:.2} vs {r}, n {}, inl {:.3}, thr {:.1}, floor {:.1} spread {:.1}, arc {:.0}, comps {}",
                    (t1 - t0).as_secs_f64() * 1e3, (t2 - t1).as_secs_f64() * 1e3, err, dot.clamp(-1.0, 1.0).acos().to_degrees(), t.radius_um, t.n_points, t.inlier_fraction, t.threshold, t.noise_floor, t.noise_spread, t.arc_deg, t.n_components);
            }
            Err(e) => println!("error {e}"),
        }
    }
}
