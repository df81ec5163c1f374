//! The physics against closed forms: a single elastic layer's indentation on the wall, the
//! axial share of friction on a rolling needle, the slice-push balance at puncture.

use insertion::tissue::{Eye, Layer, Membrane, Wall};
use insertion::{simulate, Path, Procedure};

fn eye(k1: f64, k2: f64, puncture_mn: f64, friction: f64) -> Eye {
    let m = |k1, k2, p| {
        Some(Membrane {
            k1_mn_per_mm: k1,
            k2_mn_per_mm2: k2,
            puncture_mn: p,
        })
    };
    Eye {
        standoff_um: 50.0,
        retina: Layer {
            thickness_um: 250.0,
            membrane: m(k1, k2, puncture_mn),
            cutting_mn: 0.2,
            friction_mn_per_mm: friction,
        },
        subretinal_um: 10.0,
        rpe: Layer {
            thickness_um: 20.0,
            membrane: m(100.0, 0.0, 1e6),
            cutting_mn: 1.0,
            friction_mn_per_mm: 0.0,
        },
        choroid: Layer {
            thickness_um: 200.0,
            membrane: None,
            cutting_mn: 1.0,
            friction_mn_per_mm: 0.0,
        },
        wall: Wall {
            support_mn_per_mm: 40.0,
            iop_mmhg: 0.0,
            globe_radius_mm: 12.0,
            load_radius_um: 500.0,
        },
        retina_modulus_kpa: 15.0,
        tear_strain: 0.4,
        seal_gap_um: 20.0,
    }
}

fn procedure(share: f64) -> Procedure {
    Procedure {
        tip_radius_um: 30.0,
        slicing_share: share,
        karnopp_band_um_s: 5.0,
        stop_latency_s: 0.2,
        overtravel_um: 1e6,
    }
}

struct Owned {
    axial: Vec<f64>,
    commanded: Vec<f64>,
    lateral: Vec<f64>,
    roll: Vec<f64>,
}

impl Owned {
    fn ramp(n: usize, dt: f64, speed: f64, roll: f64) -> Self {
        let axial: Vec<f64> = (0..n).map(|k| speed * k as f64 * dt).collect();
        Self {
            commanded: vec![0.0; n],
            lateral: vec![0.0; 2 * n],
            roll: vec![roll; n],
            axial,
        }
    }
    fn path(&self, dt: f64) -> Path<'_> {
        Path {
            dt_s: dt,
            axial_um: &self.axial,
            commanded_um: &self.commanded,
            lateral_um: &self.lateral,
            roll_rate_rad_s: &self.roll,
        }
    }
}

#[test]
fn a_single_elastic_layer_indents_as_two_springs_in_series() {
    // F = k1 w + k2 w² = K u and z = w + u: k2 w² + (k1 + K) w - K z = 0
    for (k1, k2) in [(25.0, 0.0), (25.0, 80.0), (5.0, 300.0)] {
        let e = eye(k1, k2, 1e6, 0.0);
        let kw = e.wall.stiffness_mn_per_mm();
        let o = Owned::ramp(1501, 0.002, 300.0, 0.0);
        let mut trace = Vec::new();
        simulate(&e, &procedure(0.6), &o.path(0.002), Some(&mut trace)).unwrap();
        let mut checked = 0;
        for row in &trace {
            let (z_um, force, deformation, wall) = (row[1], row[3], row[5], row[6]);
            if z_um <= 0.0 {
                assert_eq!(force, 0.0);
                continue;
            }
            let z = z_um * 1e-3;
            let b = k1 + kw;
            let w = if k2 > 0.0 {
                (-b + (b * b + 4.0 * k2 * kw * z).sqrt()) / (2.0 * k2)
            } else {
                kw * z / b
            };
            let local_um = deformation - wall;
            assert!(
                (local_um - w * 1e3).abs() < 1e-6,
                "k1 {k1} k2 {k2} z {z_um}: w {local_um} vs {}",
                w * 1e3
            );
            assert!(
                (force - kw * (z - w)).abs() < 1e-7 * (1.0 + force),
                "force {force} vs {}",
                kw * (z - w)
            );
            assert!((deformation - z_um).abs() < 1e-9);
            checked += 1;
        }
        assert!(checked > 1000);
    }
}

#[test]
fn friction_on_a_rolling_needle_is_axial_in_the_ratio_of_the_velocities() {
    // In the channel, withdrawing at V while rolling at ω, the tissue is dragged outward by the
    // axial part of friction: K u = -f L V / √(V² + (ω r)²), with L the length inside the retina.
    let f = 2.0; // mN/mm, large so that the drag is well above the solver's tolerance
    let (dt, n_in, n_out) = (0.002, 417, 700);
    for omega in [0.0, 3.0, 10.0, 40.0] {
        let e = eye(30.0, 0.0, 2.0, f);
        let kw = e.wall.stiffness_mn_per_mm() * 1e-3; // mN/µm
        let speed_in = 300.0;
        let v = 50.0;
        let mut o = Owned::ramp(n_in + n_out, dt, speed_in, 0.0);
        let top = o.axial[n_in - 1];
        for k in n_in..n_in + n_out {
            o.axial[k] = top - v * (k - n_in + 1) as f64 * dt;
            o.roll[k] = omega;
        }
        let mut trace = Vec::new();
        let out = simulate(&e, &procedure(0.6), &o.path(dt), Some(&mut trace)).unwrap();
        assert!(out.puncture_force_mn.is_finite());
        let slide = omega * 30.0;
        // skip the first withdrawal samples: the tissue first relaxes from the push and, without
        // rolling, sticks until friction saturates
        for (k, row) in trace.iter().enumerate().skip(n_in + 400) {
            let prev = &trace[k - 1];
            let v_rel = (row[2] - prev[2]) / dt; // the tip's velocity relative to the tissue
            assert!(
                (v_rel + v).abs() < 0.1 * v,
                "ω {omega} k {k}: the tip slides back at {v_rel} µm/s"
            );
            let contact_mm = prev[2].clamp(0.0, 250.0) * 1e-3;
            let expected_u = f * contact_mm * v_rel / (v_rel * v_rel + slide * slide).sqrt() / kw;
            assert!(
                (row[6] - expected_u).abs() < 1e-6 * (1.0 + expected_u.abs()),
                "ω {omega} k {k}: u {} vs {expected_u}",
                row[6]
            );
            assert_eq!(row[3], 0.0, "no tip force while withdrawing in the channel");
        }
    }
}

#[test]
fn rolling_lowers_the_puncture_force_by_the_slice_push_balance() {
    // a linear membrane, no wall compliance to speak of: the indentation rate is the tip speed
    // (scaled by K/(k1+K)); the puncture force falls to F_p (1 - s + s v²/(v² + (ω r)²))
    let (dt, speed) = (0.0005, 200.0);
    let e = Eye {
        wall: Wall {
            support_mn_per_mm: 1e6,
            ..eye(30.0, 0.0, 4.0, 0.0).wall
        },
        ..eye(30.0, 0.0, 4.0, 0.0)
    };
    let straight = simulate(
        &e,
        &procedure(0.6),
        &Owned::ramp(4001, dt, speed, 0.0).path(dt),
        None,
    )
    .unwrap();
    let step_force = 30.0 * speed * dt * 1e-3; // force gained per step, mN
    assert!(straight.puncture_force_mn >= 4.0 && straight.puncture_force_mn < 4.0 + step_force);
    for omega in [2.0, 6.6, 20.0] {
        let rolled = simulate(
            &e,
            &procedure(0.6),
            &Owned::ramp(4001, dt, speed, omega).path(dt),
            None,
        )
        .unwrap();
        let slide = omega * 30.0;
        let v = speed * 1e6 / (30.0 + 1e6);
        let expected = 4.0 * (0.4 + 0.6 * v * v / (v * v + slide * slide));
        assert!(
            rolled.puncture_force_mn >= expected - 1e-9
                && rolled.puncture_force_mn < expected + step_force,
            "ω {omega}: {} vs {expected}",
            rolled.puncture_force_mn
        );
        assert!(rolled.indentation_at_puncture_um < straight.indentation_at_puncture_um);
    }
}

mod one_step {
    //! `step::advance` on hand-built contacts, against the balance worked out by hand: the
    //! wall's push `K (z − ζ)` shared between the tip and the shaft's friction.

    use super::eye;
    use insertion::friction::sliced;
    use insertion::step::{advance, Contact, Geometry, Motion, Rules, LAYERS};

    const K: f64 = 0.01; // wall stiffness, mN/µm

    fn rules(share: f64) -> Rules {
        Rules {
            wall_mn_per_um: K,
            slicing_share: share,
            band_um_s: 5.0,
        }
    }

    fn still(z_um: f64) -> Motion {
        Motion {
            z_um,
            slide_um_s: 0.0,
            dt_s: 0.01,
        }
    }

    /// The retina (0-250 µm, friction 2 mN/mm) cut through and the tip withdrawn behind the
    /// front: the shaft carries 2 mN/mm × 100 µm = 0.2 mN of friction at ζ = 100 µm.
    fn in_channel() -> (Geometry, Contact) {
        let g = Geometry::of(&eye(50.0, 0.0, 1.0, 2.0));
        let mut c = Contact::new(100.0);
        c.front_um = 200.0;
        c.intact[0] = false;
        (g, c)
    }

    #[test]
    fn a_still_needle_in_its_channel_sticks_while_friction_carries_the_push() {
        let (g, mut c) = in_channel();
        // push K (110 − 100) = 0.1 mN < 0.2 mN of friction: the tissue holds, all on the shaft
        advance(&mut c, &g, &still(110.0), &rules(0.0), &mut Vec::new());
        assert_eq!(c.zeta_um, 100.0);
        assert_eq!(c.tip_mn, 0.0);
        assert!((c.friction_mn - 0.1).abs() < 1e-12, "{c:?}");
        // push 0.3 mN > 0.2 mN: the tissue slides until the push equals the full friction,
        // ζ = z − F_f / K = 130 − 20 = 110 µm (the root finder's tolerance: achieved 1e-9 µm)
        let (g, mut c) = in_channel();
        advance(&mut c, &g, &still(130.0), &rules(0.0), &mut Vec::new());
        assert!((c.zeta_um - 110.0).abs() < 1e-6, "{c:?}");
        assert_eq!(c.tip_mn, 0.0);
        assert!((c.friction_mn - 0.2).abs() < 1e-9, "{c:?}");
    }

    /// The retina cut, the tip indenting the RPE's membrane (100 mN/mm) by 2 µm: the
    /// membrane carries 0.2 mN and the shaft the rest of the push.
    #[test]
    fn a_still_needle_on_a_membrane_sticks_with_the_membrane_carrying_its_force() {
        let g = Geometry::of(&eye(50.0, 0.0, 1.0, 2.0));
        let mut c = Contact::new(262.0);
        c.front_um = 260.0;
        c.layer = 2;
        c.intact = [false, true, true, true];
        c.pressing = Some((2, 2.0));
        // push K (302 − 262) = 0.4 mN; friction over the cut retina 2 × 250e-3 = 0.5 mN
        advance(&mut c, &g, &still(302.0), &rules(0.0), &mut Vec::new());
        assert_eq!(c.zeta_um, 262.0);
        assert!((c.tip_mn - 0.2).abs() < 1e-12, "{c:?}");
        assert!((c.friction_mn - 0.2).abs() < 1e-12, "{c:?}");
        assert_eq!(c.pressing, Some((2, 2.0)));
    }

    /// At the front of a punctured layer the tip bears up to the cutting force (retina:
    /// 0.2 mN) before it cuts; at the rigid sclera it bears any push.
    #[test]
    fn a_still_tip_at_the_front_bears_up_to_the_cutting_force_and_the_sclera_any_push() {
        let g = Geometry::of(&eye(50.0, 0.0, 1.0, 0.0));
        let mut c = Contact::new(100.0);
        c.front_um = 100.0;
        c.intact[0] = false;
        // no friction (0 mN/mm): the push 0.15 mN all on the tip, below the cutting force
        advance(&mut c, &g, &still(115.0), &rules(0.0), &mut Vec::new());
        assert_eq!((c.zeta_um, c.front_um), (100.0, 100.0));
        assert!(
            (c.tip_mn - 0.15).abs() < 1e-12 && c.friction_mn == 0.0,
            "{c:?}"
        );
        // the sclera: beyond the last layer nothing gives
        let mut s = Contact::new(480.0);
        s.front_um = 480.0;
        s.layer = LAYERS;
        s.intact = [false; LAYERS];
        advance(&mut s, &g, &still(580.0), &rules(0.0), &mut Vec::new());
        assert_eq!(s.zeta_um, 480.0);
        assert!(
            (s.tip_mn - 1.0).abs() < 1e-12 && s.friction_mn == 0.0,
            "{s:?}"
        );
    }

    /// A rolling needle cutting a punctured layer: the tip's force is the cutting force left by
    /// slicing at the push velocity `(ζ − ζ_prev) / dt`, and the wall's push balances tip and
    /// friction (achieved residual ~1e-12 mN).
    #[test]
    fn a_rolling_needle_cuts_at_the_sliced_force_of_its_push_velocity() {
        let g = Geometry::of(&eye(50.0, 0.0, 1.0, 0.0));
        let mut c = Contact::new(100.0);
        c.front_um = 100.0;
        c.intact[0] = false;
        let m = Motion {
            z_um: 150.0,
            slide_um_s: 2000.0,
            dt_s: 0.01,
        };
        let r = rules(0.8);
        advance(&mut c, &g, &m, &r, &mut Vec::new());
        assert!(c.zeta_um > 100.0 && c.front_um == c.zeta_um, "{c:?}");
        let v = (c.zeta_um - 100.0) / m.dt_s;
        let expected = sliced(0.2, 0.8, v, m.slide_um_s, r.band_um_s);
        assert!(expected < 0.2 * 0.9, "slicing acts: {expected}");
        assert!(
            (c.tip_mn - expected).abs() < 1e-9,
            "{} vs {expected}",
            c.tip_mn
        );
        assert!((K * (m.z_um - c.zeta_um) - c.tip_mn).abs() < 1e-9, "{c:?}");
    }

    /// Karnopp's stick holds both ways and at its edge: a withdrawing needle drags the tissue
    /// back only once its pull passes the friction, and a push within the 1 nN slack of the
    /// friction limit (a step that slid exactly at it) does not move the tissue.
    #[test]
    fn the_stick_holds_both_ways_up_to_the_friction_limit_and_its_slack() {
        let at = |z: f64| {
            let (g, mut c) = in_channel();
            advance(&mut c, &g, &still(z), &rules(0.0), &mut Vec::new());
            c
        };
        // withdrawing by 10 µm: a pull of 0.1 mN held by 0.2 mN of friction
        let c = at(90.0);
        assert_eq!((c.zeta_um, c.tip_mn), (100.0, 0.0));
        assert!((c.friction_mn + 0.1).abs() < 1e-12, "{c:?}");
        // the friction limit ± 0.5 nN either way: held
        for z in [100.0 + 20.00005, 100.0 - 19.99995] {
            let c = at(z);
            assert_eq!(c.zeta_um, 100.0, "z = {z}: {c:?}");
        }
        // 30 µm back: a pull of 0.3 mN drags the tissue back to ζ = z + F_f / K = 90 µm
        let c = at(70.0);
        assert!((c.zeta_um - 90.0).abs() < 1e-6, "{c:?}");
    }

    /// Which bound the tip meets at the front decides how a still needle shares a push with the
    /// shaft's friction (retina cut, 0.5 mN of friction at the RPE's top, 260 µm): a punctured
    /// membrane's layer bears up to its cutting force (1 mN), an intact membrane nothing until
    /// indented; the front in a punctured layer with friction behind it bears up to the cutting
    /// force and the friction the rest.
    #[test]
    fn the_front_bears_the_cutting_force_in_a_punctured_layer_and_nothing_at_an_intact_membrane() {
        let g = Geometry::of(&eye(50.0, 0.0, 1.0, 2.0));
        let at_rpe = |intact: bool, z: f64| {
            let mut c = Contact::new(260.0);
            c.front_um = 260.0;
            c.layer = 2;
            c.intact = [false, true, intact, true];
            advance(&mut c, &g, &still(z), &rules(0.0), &mut Vec::new());
            c
        };
        // push 0.3 mN
        let punctured = at_rpe(false, 290.0);
        assert_eq!(punctured.zeta_um, 260.0);
        assert!(
            (punctured.tip_mn - 0.3).abs() < 1e-12 && punctured.friction_mn.abs() < 1e-12,
            "{punctured:?}"
        );
        let intact = at_rpe(true, 290.0);
        assert_eq!(intact.zeta_um, 260.0);
        assert!(
            intact.tip_mn == 0.0 && (intact.friction_mn - 0.3).abs() < 1e-12,
            "{intact:?}"
        );
        // in the retina at 100 µm, cut to there: 0.2 mN of friction, cutting force 0.2 mN
        let in_retina = |z: f64| {
            let mut c = Contact::new(100.0);
            c.front_um = 100.0;
            c.intact[0] = false;
            advance(&mut c, &g, &still(z), &rules(0.0), &mut Vec::new());
            c
        };
        let c = in_retina(130.0); // push 0.3 mN: the tip 0.2 (all it bears), the shaft 0.1
        assert_eq!((c.zeta_um, c.front_um), (100.0, 100.0));
        assert!(
            (c.tip_mn - 0.2).abs() < 1e-12 && (c.friction_mn - 0.1).abs() < 1e-12,
            "{c:?}"
        );
        let c = in_retina(110.0); // push 0.1 mN: all on the tip
        assert!(
            (c.tip_mn - 0.1).abs() < 1e-12 && c.friction_mn.abs() < 1e-12,
            "{c:?}"
        );
    }
}
