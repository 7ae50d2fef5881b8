//! `rlbook trace`: step one of the Gymnasium ports open-loop from a given state and print the
//! trajectory as JSON, so that anyone can compare it with their own Gymnasium.
//!
//! Request (a file, or stdin when the path is `-` or absent):
//! `{"env": "CartPole-v1", "state": [x, x_dot, theta, theta_dot], "actions": [1, 0, ...]}`, with
//! `state` `[theta, theta_dot]` for Pendulum-v1 (actions are torques), `[position, velocity]` for
//! MountainCar-v0, an integer for Taxi-v3 and CliffWalking-v1, and for Blackjack-v1 `"cards"`
//! (dealer's two, player's two, then every later draw) instead of `state`. Optional
//! `"time_limit": false` steps past the registered limit.

use anyhow::{Context, Result, anyhow, bail};
use rlbook::env::{
    Blackjack, BlackjackObs, CartPole, CartPoleState, CliffWalking, Env, MountainCar,
    MountainCarState, Pendulum, PendulumState, Taxi,
};
use serde_json::{Map, Value, json};
use std::io::Read;
use std::path::Path;

const ENVS: [&str; 6] = [
    "Blackjack-v1",
    "CliffWalking-v1",
    "Taxi-v3",
    "CartPole-v1",
    "Pendulum-v1",
    "MountainCar-v0",
];

/// Reads the request from `path` (stdin for `None` or `-`) and prints the trajectory.
pub fn run(path: Option<&Path>) -> Result<()> {
    let text = match path {
        Some(p) if p != Path::new("-") => {
            std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?
        }
        _ => {
            let mut s = String::new();
            std::io::stdin()
                .read_to_string(&mut s)
                .context("reading the request from stdin")?;
            s
        }
    };
    let out = trace(&text)?;
    super::out::say!("{out}");
    Ok(())
}

/// The trajectory for a request, as the JSON text to print.
pub fn trace(request: &str) -> Result<String> {
    let req: Value = serde_json::from_str(request).context("malformed JSON request")?;
    let req = req
        .as_object()
        .ok_or_else(|| anyhow!("the request must be a JSON object"))?;
    let env = req
        .get("env")
        .and_then(Value::as_str)
        .ok_or_else(|| anyhow!("field `env`: missing or not a string; one of {ENVS:?}"))?;
    let state_field = if env == "Blackjack-v1" {
        "cards"
    } else {
        "state"
    };
    for key in req.keys() {
        if !["env", "actions", "time_limit", state_field].contains(&key.as_str()) {
            bail!("field `{key}`: not a field of a {env} request");
        }
    }
    let time_limit = match req.get("time_limit") {
        None => true,
        Some(v) => v
            .as_bool()
            .ok_or_else(|| anyhow!("field `time_limit`: must be true or false"))?,
    };
    let actions = req
        .get("actions")
        .and_then(Value::as_array)
        .ok_or_else(|| anyhow!("field `actions`: missing or not a list"))?;
    let state = req
        .get(state_field)
        .ok_or_else(|| anyhow!("field `{state_field}`: missing"))?;
    let steps = match env {
        "CartPole-v1" => {
            let s = floats(state, 4)?;
            let start = CartPoleState::from_array([s[0], s[1], s[2], s[3]]);
            roll(
                CartPole::new(),
                start,
                discrete(actions)?,
                time_limit,
                floats_json,
            )?
        }
        "Pendulum-v1" => {
            let s = floats(state, 2)?;
            let start = PendulumState {
                theta: s[0],
                theta_dot: s[1],
            };
            let torques = actions
                .iter()
                .enumerate()
                .map(|(i, a)| {
                    // A torque is given to Gymnasium as a float32 array.
                    a.as_f64()
                        .map(|x| x as f32)
                        .ok_or_else(|| anyhow!("field `actions[{i}]`: not a number"))
                })
                .collect::<Result<Vec<_>>>()?;
            roll(Pendulum::new(), start, torques, time_limit, floats_json)?
        }
        "MountainCar-v0" => {
            let s = floats(state, 2)?;
            let start = MountainCarState {
                position: s[0],
                velocity: s[1],
            };
            roll(
                MountainCar::new(),
                start,
                discrete(actions)?,
                time_limit,
                floats_json,
            )?
        }
        "Taxi-v3" => roll(
            Taxi::new(),
            index(state)?,
            discrete(actions)?,
            time_limit,
            |o| json!(o),
        )?,
        "CliffWalking-v1" => roll(
            CliffWalking::new(),
            index(state)?,
            discrete(actions)?,
            time_limit,
            |o| json!(o),
        )?,
        "Blackjack-v1" => blackjack(state, discrete(actions)?, time_limit)?,
        other => bail!("field `env`: unknown environment `{other}`; one of {ENVS:?}"),
    };
    let mut out = Map::new();
    out.insert("steps".into(), Value::Array(steps));
    Ok(Value::Object(out).to_string())
}

fn floats(v: &Value, n: usize) -> Result<Vec<f64>> {
    let list = v
        .as_array()
        .ok_or_else(|| anyhow!("field `state`: must be a list of {n} numbers"))?;
    if list.len() != n {
        bail!("field `state`: has {} numbers, needs {n}", list.len());
    }
    list.iter()
        .enumerate()
        .map(|(i, x)| {
            x.as_f64()
                .ok_or_else(|| anyhow!("field `state[{i}]`: not a number"))
        })
        .collect()
}

fn index(v: &Value) -> Result<usize> {
    v.as_u64()
        .map(|i| i as usize)
        .ok_or_else(|| anyhow!("field `state`: must be a non-negative integer"))
}

fn discrete(actions: &[Value]) -> Result<Vec<usize>> {
    actions
        .iter()
        .enumerate()
        .map(|(i, a)| {
            a.as_u64()
                .map(|x| x as usize)
                .ok_or_else(|| anyhow!("field `actions[{i}]`: not a non-negative integer"))
        })
        .collect()
}

fn floats_json<O: AsRef<[f32]>>(o: &O) -> Value {
    // serde_json writes the f64 of the f32, which is the float32's exact value.
    Value::Array(o.as_ref().iter().map(|&x| json!(f64::from(x))).collect())
}

fn roll<E: Env>(
    mut env: E,
    start: E::State,
    actions: Vec<E::Action>,
    time_limit: bool,
    obs: impl Fn(&E::Obs) -> Value,
) -> Result<Vec<Value>> {
    env.set_state(start).context("field `state`")?;
    if !time_limit {
        env.set_max_steps(None);
    }
    steps(&mut env, actions, obs)
}

fn steps<E: Env>(
    env: &mut E,
    actions: Vec<E::Action>,
    obs: impl Fn(&E::Obs) -> Value,
) -> Result<Vec<Value>> {
    let mut out = Vec::new();
    for (i, a) in actions.into_iter().enumerate() {
        let s = env
            .step(a)
            .with_context(|| format!("field `actions[{i}]`"))?;
        out.push(json!({
            "obs": obs(&s.obs),
            "reward": s.reward,
            "terminated": s.terminated,
            "truncated": s.truncated,
        }));
        if s.done() {
            break;
        }
    }
    Ok(out)
}

fn blackjack(cards: &Value, actions: Vec<usize>, time_limit: bool) -> Result<Vec<Value>> {
    let list = cards
        .as_array()
        .ok_or_else(|| anyhow!("field `cards`: must be a list of card values 1..=10"))?;
    let cards = list
        .iter()
        .enumerate()
        .map(|(i, c)| {
            c.as_u64()
                .filter(|c| (1..=10).contains(c))
                .map(|c| c as u8)
                .ok_or_else(|| anyhow!("field `cards[{i}]`: not a card value 1..=10"))
        })
        .collect::<Result<Vec<u8>>>()?;
    if cards.len() < 4 {
        bail!("field `cards`: needs at least the 4 cards of the deal");
    }
    let mut env = Blackjack::scripted(cards).context("field `cards`")?;
    if !time_limit {
        env.set_max_steps(None);
    }
    let mut unused = rlbook::rng::stream(0, "trace");
    env.reset(&mut unused).context("field `cards`")?;
    steps(&mut env, actions, |o: &BlackjackObs| {
        json!([o.player_sum, o.dealer_showing, u8::from(o.usable_ace)])
    })
    .map_err(|e| {
        if format!("{e:#}").contains("exhausted") {
            anyhow!("field `cards`: too few cards for the actions ({e:#})")
        } else {
            e
        }
    })
}
