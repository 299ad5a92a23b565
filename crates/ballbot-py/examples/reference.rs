//! Reference numbers straight from `ballbot-core`, for the Python tests.
//!
//! Reads a JSON request on stdin (model parameters, states, torques, LQR
//! weights and closed-loop runs), computes every quantity the Python API
//! exposes with the core's own functions, and prints JSON on stdout. The
//! Python tests call the extension with the same inputs and require the
//! same bits, so the glue (keyword names, array conversion, run settings,
//! recording) is checked against code that does not go through it.
//!
//! `cargo run -p ballbot-py --example reference < request.json`

use std::io::Read;

use ballbot_core::control::{lqr, BallbotPid, Controller, Linearize, StateFeedback};
use ballbot_core::integrate::{rk4_step, Dopri5Options};
use ballbot_core::models::ballbot::{STATES, THESIS_AZIMUTHS_DEG};
use ballbot_core::sim::{simulate, BodyTilt, ClosedLoop, Outcome, PlantIntegrator};
use ballbot_core::{with_wheel_count, Ballbot, BallbotParams, Dynamics};
use serde_json::{json, Value};

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

fn number(v: &Value, what: &str) -> Result<f64> {
    v.as_f64().ok_or_else(|| format!("{what} must be a number").into())
}

fn vector<const N: usize>(v: &Value, what: &str) -> Result<[f64; N]> {
    let items =
        v.as_array().filter(|a| a.len() == N).ok_or_else(|| format!("{what} must hold {N} numbers"))?;
    let mut out = [0.0; N];
    for (o, item) in out.iter_mut().zip(items) {
        *o = number(item, what)?;
    }
    Ok(out)
}

fn matrix<const R: usize, const C: usize>(v: &Value, what: &str) -> Result<[[f64; C]; R]> {
    let rows = v.as_array().filter(|a| a.len() == R).ok_or_else(|| format!("{what} must have {R} rows"))?;
    let mut out = [[0.0; C]; R];
    for (o, row) in out.iter_mut().zip(rows) {
        *o = vector(row, what)?;
    }
    Ok(out)
}

/// The scalar parameters: the defaults with the request's values.
fn params(v: &Value) -> Result<BallbotParams<f64>> {
    let mut values = BallbotParams::<f64>::default().to_array();
    for (value, name) in values.iter_mut().zip(BallbotParams::<f64>::NAMES) {
        if let Some(given) = v.get(name) {
            *value = number(given, name)?;
        }
    }
    Ok(BallbotParams::from_array(&values))
}

/// The wheel set (deg): the request's `wheel_azimuths_deg`, else the thesis's.
fn wheel_set(v: &Value) -> Result<Vec<f64>> {
    match v.as_array() {
        Some(items) => items.iter().map(|d| number(d, "wheel_azimuths_deg")).collect(),
        None => Ok(THESIS_AZIMUTHS_DEG.to_vec()),
    }
}

/// One closed-loop run as the Python `simulate` describes it.
fn run<const W: usize>(model: &Ballbot<f64, W>, gain: &[[f64; STATES]; W], spec: &Value) -> Result<Value> {
    let get = |key: &str| spec.get(key).ok_or_else(|| format!("run needs {key}"));
    let control_rate = number(get("control_rate")?, "control_rate")?;
    let mut settings = ClosedLoop::<f64, W>::new(number(get("t_final")?, "t_final")?);
    settings.control_period = 1.0 / control_rate;
    settings.integrator = match spec.get("substeps").and_then(Value::as_u64) {
        Some(substeps) => PlantIntegrator::Rk4 { substeps: substeps as usize },
        None => PlantIntegrator::Dopri5(Dopri5Options {
            rtol: number(get("rtol")?, "rtol")?,
            atol: number(get("atol")?, "atol")?,
            ..Dopri5Options::default()
        }),
    };
    settings.input_limit = [number(get("torque_limit")?, "torque_limit")?; W];
    settings.max_tilt = number(get("max_tilt")?, "max_tilt")?;
    let x0 = vector::<STATES>(get("x0")?, "x0")?;
    let bandwidths: Vec<f64> = match spec.get("bandwidths").and_then(Value::as_array) {
        Some(b) => b.iter().map(|v| number(v, "bandwidths")).collect::<Result<_>>()?,
        None => Vec::new(),
    };
    let mut controller: Box<dyn Controller<f64, STATES, W>> =
        match (get("controller")?.as_str().unwrap_or_default(), bandwidths.as_slice()) {
            ("lqr", []) => Box::new(StateFeedback::new(*gain)),
            ("pole_placement", &[tilt, heading]) => {
                Box::new(BallbotPid::pole_placement(model, tilt, heading).ok_or("no mixer")?)
            }
            ("position_hold", &[tilt, heading, position, lean]) => {
                Box::new(BallbotPid::position_hold(model, tilt, heading, position, lean).ok_or("no mixer")?)
            }
            (other, b) => {
                return Err(format!("unknown controller {other} with {} bandwidths", b.len()).into())
            }
        };
    let (mut times, mut states, mut torques) = (Vec::new(), Vec::new(), Vec::new());
    let (outcome, x_end) = simulate(model, controller.as_mut(), settings, x0, |s| {
        times.push(s.t);
        states.push(s.x.to_vec());
        torques.push(s.applied.to_vec());
    })?;
    let end = times.len() as f64 * settings.control_period;
    times.push(end);
    states.push(x_end.to_vec());
    let outcome = match outcome {
        Outcome::Completed => json!({"kind": "completed", "t": end, "tilt": null}),
        Outcome::Fell { t, tilt } => json!({"kind": "fell", "t": t, "tilt": tilt}),
        other => return Err(format!("reference run did not complete or fall: {other}").into()),
    };
    Ok(json!({"times": times, "states": states, "torques": torques, "outcome": outcome}))
}

fn main() -> Result<()> {
    let mut input = String::new();
    std::io::stdin().read_to_string(&mut input)?;
    let request: Value = serde_json::from_str(&input)?;
    let degrees = wheel_set(&request["wheel_azimuths_deg"])?;
    let out = with_wheel_count!(degrees.len(), W => {
        let degrees: [f64; W] = core::array::from_fn(|i| degrees[i]);
        answer(&request, Ballbot::new(params(&request["params"])?.with_wheel_azimuths_deg(degrees))?)?
    }, else return Err(format!("no model with {} wheels", degrees.len()).into()));
    println!("{out}");
    Ok(())
}

/// Every quantity of `request` computed on `model`.
fn answer<const W: usize>(request: &Value, model: Ballbot<f64, W>) -> Result<Value> {
    let dt = number(&request["dt"], "dt")?;
    let pairs =
        request["states"].as_array().zip(request["torques"].as_array()).ok_or("states and torques")?;
    let mut out = serde_json::Map::new();
    let names = ["derivative", "rk4", "rk45", "A", "B", "energy", "wheel_speeds", "tilt"];
    let mut columns: Vec<Vec<Value>> = vec![Vec::new(); names.len()];
    for (x, tau) in pairs.0.iter().zip(pairs.1) {
        let x = vector::<STATES>(x, "state")?;
        let tau = vector::<W>(tau, "torque")?;
        let (rk45, _) = Dopri5Options::default().integrate(&model, 0.0, &x, &tau, dt)?;
        let (a, b) = model.jacobians(&x, &tau);
        let (kinetic, potential) = model.energy(&x);
        let row = [
            json!(model.derivative(0.0, &x, &tau)),
            json!(rk4_step(&model, 0.0, &x, &tau, dt)),
            json!(rk45),
            json!(a),
            json!(b.map(|row| row.to_vec())),
            json!([kinetic, potential]),
            json!(model.wheel_speeds(&x).to_vec()),
            json!(model.tilt(&x)),
        ];
        for (column, value) in columns.iter_mut().zip(row) {
            column.push(value);
        }
    }
    for (name, column) in names.iter().zip(columns) {
        out.insert(name.to_string(), Value::Array(column));
    }
    let (a, b) = model.jacobians(&[0.0; STATES], &[0.0; W]);
    let q = matrix::<STATES, STATES>(&request["Q"], "Q")?;
    let r = matrix::<W, W>(&request["R"], "R")?;
    let solution = lqr(&a, &b, &q, &r, None)?;
    out.insert("K".into(), json!(solution.k.to_vec()));
    out.insert("S".into(), json!(solution.x));
    let runs = request["runs"].as_array().ok_or("runs")?;
    let runs: Vec<Value> = runs.iter().map(|spec| run(&model, &solution.k, spec)).collect::<Result<_>>()?;
    out.insert("runs".into(), Value::Array(runs));
    Ok(Value::Object(out))
}
