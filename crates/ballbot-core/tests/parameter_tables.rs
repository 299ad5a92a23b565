//! The generated parameter tables (`codegen/ballbot_codegen/params.py`):
//! their defaults are the models' published values to the bit, and the
//! table's constants describe the struct they come with.

use ballbot_core::{BallbotParams, CartParams, ThesisParams};

/// The default robot of `docs/model.md` from its primitive description: a 10 kg solid-cylinder
/// body (radius 0.15 m, length 0.5 m), 60 g solid-disc wheels (radius
/// 3.5 cm, width 3 cm) with a 2.7:1 gear on a 2.38e-5 kg m^2 rotor, the
/// contact zenith 38.8721 deg.
fn spec_robot<T: ballbot_core::Real>() -> BallbotParams<T> {
    let (gear, rotor) = (2.7, 2.38e-5);
    BallbotParams::with_cylinder_body(
        0.25,
        1.5,
        2.0 / 3.0,
        10.0,
        0.75,
        (0.15, 0.5),
        (0.035, 0.06, 0.03),
        gear * gear * rotor,
        38.8721,
        9.81,
    )
}

fn bits64(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn bits32(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn the_ballbot_default_is_the_spec_robot_to_the_bit() {
    let table = BallbotParams::<f64>::default();
    let spec = spec_robot::<f64>();
    assert_eq!(bits64(&table.to_array()), bits64(&spec.to_array()));
    assert_eq!(bits64(&table.wheel_azimuths), bits64(&spec.wheel_azimuths));
    // f32 models (the firmware) round the same f64 values.
    let (table, spec) = (BallbotParams::<f32>::default(), spec_robot::<f32>());
    assert_eq!(bits32(&table.to_array()), bits32(&spec.to_array()));
}

#[test]
fn the_thesis_and_cart_defaults_are_their_published_values() {
    // The thesis's section 1.4 (motor tilt 2.2492 rad, I_rot 2.38 kg m^2 as printed, g 9.806).
    let thesis =
        [0.25, 0.35, 0.15, 2.2492, 0.08, 0.035, 1.5, 10.0, 0.5, 0.15, 0.75, 0.06, 0.03, 2.7, 2.38, 9.806];
    assert_eq!(bits64(&ThesisParams::<f64>::default().to_array()), bits64(&thesis));
    let cart = [2.0, 0.02, 0.03, 0.0, 0.1, 0.035, 0.0, 0.0];
    assert_eq!(bits64(&CartParams::<f64>::default().to_array()), bits64(&cart));
}

/// `DEFAULTS` is `Default` in f64; the names are distinct identifiers;
/// every value has a unit and a description; the array round trip is
/// the identity.
fn check_table<const P: usize>(
    names: &[&str; P],
    units: &[&str; P],
    docs: &[&str; P],
    defaults: &[f64; P],
    default: [f64; P],
    round_trip: impl Fn([f64; P]) -> [f64; P],
) {
    assert_eq!(bits64(defaults), bits64(&default));
    for (i, name) in names.iter().enumerate() {
        assert!(!name.is_empty() && name.chars().all(|c| c.is_ascii_lowercase() || c == '_'), "{name}");
        assert!(!names[..i].contains(name), "{name} twice");
        assert!(!units[i].is_empty() && !docs[i].is_empty(), "{name}");
    }
    let probe: [f64; P] = core::array::from_fn(|i| i as f64 + 0.5);
    assert_eq!(round_trip(probe), probe);
}

#[test]
fn each_table_describes_its_struct() {
    type B = BallbotParams<f64>;
    check_table(&B::NAMES, &B::UNITS, &B::DOCS, &B::DEFAULTS, B::default().to_array(), |p| {
        B::from_array(&p).to_array()
    });
    type Th = ThesisParams<f64>;
    check_table(&Th::NAMES, &Th::UNITS, &Th::DOCS, &Th::DEFAULTS, Th::default().to_array(), |p| {
        Th::from_array(&p).to_array()
    });
    type C = CartParams<f64>;
    check_table(&C::NAMES, &C::UNITS, &C::DOCS, &C::DEFAULTS, C::default().to_array(), |p| {
        C::from_array(&p).to_array()
    });
}

#[test]
fn every_rule_of_the_table_names_its_field() {
    // Each value alone made zero, then negative: a field with a rule
    // rejects one of them naming itself; the others accept both.
    let ballbot_free = ["body_com_height"];
    for i in 0..BallbotParams::<f64>::NAMES.len() {
        for v in [0.0, -1.0] {
            let mut p = BallbotParams::<f64>::DEFAULTS;
            p[i] = v;
            let name = BallbotParams::<f64>::NAMES[i];
            let built = BallbotParams::<f64>::from_array(&p).validate();
            match built {
                Err(e) => assert_eq!(e.field, name, "{e}"),
                Ok(()) => {
                    assert!(ballbot_free.contains(&name) || (v == 0.0 && name == "gravity"), "{name} = {v}")
                }
            }
        }
    }
    for i in 0..ThesisParams::<f64>::NAMES.len() {
        let mut p = ThesisParams::<f64>::DEFAULTS;
        p[i] = -1.0;
        let e = ThesisParams::from_array(&p).validate().unwrap_err();
        assert_eq!(e.field, ThesisParams::<f64>::NAMES[i], "{e}");
    }
    for i in 0..CartParams::<f64>::NAMES.len() {
        let mut p = CartParams::<f64>::DEFAULTS;
        p[i] = -1.0;
        let name = CartParams::<f64>::NAMES[i];
        match CartParams::from_array(&p).validate() {
            Err(e) => assert_eq!(e.field, name, "{e}"),
            Ok(()) => assert_eq!(name, "com_x"),
        }
    }
}
