//! `Blackjack-v1`, faithful to Gymnasium 1.2.3 (`gymnasium.envs.toy_text.blackjack`) as
//! `gym.make` registers it: `sab=True`, `natural=False` (the class defaults are both `False`;
//! the registration differs).
//!
//! Simplified blackjack against a dealer, drawing from an infinite deck (with replacement):
//! each card is 1 (ace), 2..9 with probability 1/13, or 10 (ten, jack, queen, king) with 4/13.
//!
//! - **Actions**: `Discrete(2)`: 0 stick, 1 hit.
//! - **Observation**: `(player_sum, dealer_showing, usable_ace)` in `Tuple(Discrete(32),
//!   Discrete(11), Discrete(2))`. Player sums start from 4 (two aces count 12; 2 + 2 is 4); after
//!   a bust the terminal observation holds the bust sum (up to 31). The ace counts 11 ("usable")
//!   whenever that does not bust the hand.
//! - **Reward**: hit: −1 on a bust (terminal), else 0. Stick: +1 win, 0 draw, −1 loss, after the
//!   dealer draws to 17 or more, standing on soft 17. With `sab=True` a player natural (ace + ten
//!   in two cards) against a dealer without one wins +1, even against a dealer's three-card 21;
//!   two naturals draw. There is no 1.5 payout (that needs `sab=False, natural=True`).
//! - **Start state**: dealer's two cards, then the player's two, from the card source.
//! - **Termination**: a bust, or sticking.
//! - **Truncation**: none (`gym.make` adds no `TimeLimit`).
//!
//! Cards come from a [`CardSource`]: random (rlbook's own generator, seeded from the caller's
//! stream at every reset) or scripted (a given sequence, in the order Gymnasium draws: dealer's
//! two, player's two, the player's hits, then the dealer's draws).

use super::{Env, Space, Step, TimeLimit, check_discrete, env_error};
use crate::Result;
use crate::mdp::{TabularMdp, Transition};
use crate::rng::Rng;
use rand::{Rng as _, RngExt, SeedableRng};

const ID: &str = "Blackjack-v1";

/// The 13 ranks of Gymnasium's infinite deck by value.
pub const DECK: [u8; 13] = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 10, 10, 10];

/// The probability of drawing a card of value `c` (1..=10).
pub fn card_prob(c: u8) -> f64 {
    if c == 10 { 4.0 / 13.0 } else { 1.0 / 13.0 }
}

/// Where the cards come from.
#[derive(Debug, Clone)]
pub enum CardSource {
    /// Uniform over [`DECK`] from rlbook's own generator, reseeded from the caller's stream at
    /// every reset.
    Random(Box<Rng>),
    /// A fixed sequence of card values (1..=10); `next` is the index of the next card to deal.
    Scripted {
        /// The cards, in the order they are dealt.
        cards: Vec<u8>,
        /// Index of the next card.
        next: usize,
    },
}

impl CardSource {
    fn draw(&mut self) -> Result<u8> {
        match self {
            CardSource::Random(rng) => Ok(DECK[rng.random_range(0..DECK.len())]),
            CardSource::Scripted { cards, next } => {
                let c = *cards.get(*next).ok_or_else(|| {
                    env_error(
                        ID,
                        format!("scripted card source exhausted after {next} cards"),
                    )
                })?;
                *next += 1;
                Ok(c)
            }
        }
    }
}

/// The hands (`env.unwrapped.player`, `env.unwrapped.dealer`), the full state of an episode.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BlackjackState {
    /// The player's cards, in the order dealt.
    pub player: Vec<u8>,
    /// The dealer's cards: `dealer[0]` is the one showing.
    pub dealer: Vec<u8>,
}

/// Gymnasium's observation `(player_sum, dealer_showing, usable_ace)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct BlackjackObs {
    /// The player's sum, with a usable ace counted 11: 4..=21, or 22..=31 after a bust.
    pub player_sum: u8,
    /// The dealer's showing card, 1 (ace) ..= 10.
    pub dealer_showing: u8,
    /// Whether the player holds an ace counted as 11.
    pub usable_ace: bool,
}

/// Whether a hand holds an ace that can count 11 without busting.
pub fn usable_ace(hand: &[u8]) -> bool {
    let s: u32 = hand.iter().map(|&c| u32::from(c)).sum();
    hand.contains(&1) && s + 10 <= 21
}

/// The hand's total, with a usable ace counted 11.
pub fn sum_hand(hand: &[u8]) -> u32 {
    let s: u32 = hand.iter().map(|&c| u32::from(c)).sum();
    if usable_ace(hand) { s + 10 } else { s }
}

/// The hand's score: its total, or 0 if bust.
pub fn score(hand: &[u8]) -> u32 {
    let s = sum_hand(hand);
    if s > 21 { 0 } else { s }
}

/// Whether a hand is a natural: exactly an ace and a ten.
pub fn is_natural(hand: &[u8]) -> bool {
    hand.len() == 2 && hand.contains(&1) && hand.contains(&10)
}

fn cmp(a: u32, b: u32) -> f64 {
    f64::from(u8::from(a > b)) - f64::from(u8::from(a < b))
}

/// `Blackjack-v1` (see the module docs for the spec).
#[derive(Debug, Clone)]
pub struct Blackjack {
    state: BlackjackState,
    source: CardSource,
    limit: TimeLimit,
}

impl Default for Blackjack {
    fn default() -> Self {
        Self::new()
    }
}

impl Blackjack {
    /// A new environment with a random card source.
    pub fn new() -> Self {
        Self::with_source(CardSource::Random(Box::new(Rng::seed_from_u64(0))))
    }

    /// A new environment dealing `cards` in order (values 1..=10).
    pub fn scripted(cards: Vec<u8>) -> Result<Self> {
        let mut env = Self::new();
        env.set_cards(cards)?;
        Ok(env)
    }

    fn with_source(source: CardSource) -> Self {
        Blackjack {
            state: BlackjackState {
                player: vec![],
                dealer: vec![],
            },
            source,
            limit: TimeLimit::new(None),
        }
    }

    /// Replaces the card source by the scripted sequence `cards` (values 1..=10), dealt from
    /// its start.
    pub fn set_cards(&mut self, cards: Vec<u8>) -> Result<()> {
        if let Some(c) = cards.iter().find(|&&c| !(1..=10).contains(&c)) {
            return Err(env_error(ID, format!("card value {c} outside 1..=10")));
        }
        self.source = CardSource::Scripted { cards, next: 0 };
        Ok(())
    }

    /// The card source (for a scripted one, how far it has been dealt).
    pub fn source(&self) -> &CardSource {
        &self.source
    }

    fn obs(&self) -> BlackjackObs {
        // Both sums are at most 10 × (cards dealt), far below u8::MAX in any real game; the
        // saturation only matters for absurd states, which `set_state` rejects.
        BlackjackObs {
            player_sum: sum_hand(&self.state.player).min(255) as u8,
            dealer_showing: self.state.dealer[0],
            usable_ace: usable_ace(&self.state.player),
        }
    }
}

impl Env for Blackjack {
    type Obs = BlackjackObs;
    type Action = usize;
    type State = BlackjackState;

    fn id(&self) -> &'static str {
        ID
    }

    fn action_space(&self) -> Space {
        Space::Discrete { n: 2 }
    }

    fn observation_space(&self) -> Space {
        Space::Tuple(vec![
            Space::Discrete { n: 32 },
            Space::Discrete { n: 11 },
            Space::Discrete { n: 2 },
        ])
    }

    fn reset(&mut self, rng: &mut Rng) -> Result<BlackjackObs> {
        if let CardSource::Random(own) = &mut self.source {
            **own = Rng::seed_from_u64(rng.next_u64());
        }
        let dealer = vec![self.source.draw()?, self.source.draw()?];
        let player = vec![self.source.draw()?, self.source.draw()?];
        self.state = BlackjackState { player, dealer };
        self.limit.restart();
        Ok(self.obs())
    }

    fn step(&mut self, action: usize) -> Result<Step<BlackjackObs>> {
        check_discrete(ID, action, 2)?;
        self.limit.check(ID)?;
        let (reward, terminated) = if action == 1 {
            let c = self.source.draw()?;
            self.state.player.push(c);
            if sum_hand(&self.state.player) > 21 {
                (-1.0, true)
            } else {
                (0.0, false)
            }
        } else {
            // Draw into a copy so that an exhausted script leaves the state untouched.
            let mut dealer = self.state.dealer.clone();
            while sum_hand(&dealer) < 17 {
                dealer.push(self.source.draw()?);
            }
            self.state.dealer = dealer;
            let (p, d) = (&self.state.player, &self.state.dealer);
            let mut reward = cmp(score(p), score(d));
            if is_natural(p) && !is_natural(d) {
                reward = 1.0;
            }
            (reward, true)
        };
        let truncated = self.limit.advance(terminated);
        Ok(Step {
            obs: self.obs(),
            reward,
            terminated,
            truncated,
        })
    }

    fn state(&self) -> BlackjackState {
        self.state.clone()
    }

    /// Accepts hands of at least two cards each, with card values in 1..=10 and at most 21
    /// cards per hand.
    fn set_state(&mut self, state: BlackjackState) -> Result<BlackjackObs> {
        for (name, hand) in [("player", &state.player), ("dealer", &state.dealer)] {
            if hand.len() < 2 || hand.len() > 21 {
                return Err(env_error(
                    ID,
                    format!("{name} hand has {} cards (2..=21 allowed)", hand.len()),
                ));
            }
            if let Some(c) = hand.iter().find(|&&c| !(1..=10).contains(&c)) {
                return Err(env_error(ID, format!("{name} card {c} outside 1..=10")));
            }
        }
        self.state = state;
        self.limit.restart();
        Ok(self.obs())
    }

    fn time_limit(&self) -> &TimeLimit {
        &self.limit
    }

    fn time_limit_mut(&mut self) -> &mut TimeLimit {
        &mut self.limit
    }
}

/// The dealer's final outcome for a showing card: probabilities of ending on 17, 18, 19, 20,
/// 21 (not a natural), a natural, and a bust, in that order. Exact for the infinite deck, the
/// hidden card included.
pub fn dealer_outcomes(showing: u8) -> [f64; 7] {
    fn play(hard: u32, ace: bool, p: f64, out: &mut [f64; 7]) {
        let value = if ace && hard + 10 <= 21 {
            hard + 10
        } else {
            hard
        };
        if value > 21 {
            out[6] += p;
        } else if value >= 17 {
            out[(value - 17) as usize] += p;
        } else {
            for c in 1..=10u8 {
                play(hard + u32::from(c), ace || c == 1, p * card_prob(c), out);
            }
        }
    }
    let mut out = [0.0; 7];
    for h in 1..=10u8 {
        let p = card_prob(h);
        if is_natural(&[showing, h]) {
            out[5] += p;
        } else {
            play(
                u32::from(showing) + u32::from(h),
                showing == 1 || h == 1,
                p,
                &mut out,
            );
        }
    }
    out
}

/// Blackjack's exact model (infinite deck) as a [`TabularMdp`], with the index layout.
///
/// The states are the observations `(player_sum 4..=21, dealer_showing 1..=10, usable_ace)`,
/// plus one state per showing card for a player *natural* (the observation `(21, d, 1)` of a
/// two-card ace + ten, which pays differently on sticking under `sab=True`; without this split
/// the model would not be exact), plus one absorbing terminal state. Observations with a usable
/// ace and a sum below 12 cannot occur and are marked terminal. The dealer's play is folded into
/// the stick outcome via [`dealer_outcomes`], which is exact because the dealer's hidden card is
/// independent of everything the player has seen.
#[derive(Debug, Clone)]
pub struct BlackjackModel {
    /// The MDP: actions 0 stick, 1 hit.
    pub mdp: TabularMdp,
}

/// Number of states of [`BlackjackModel`]: 360 observations, 10 naturals, 1 terminal.
pub const MODEL_STATES: usize = 18 * 10 * 2 + 10 + 1;
const TERMINAL: usize = MODEL_STATES - 1;

impl BlackjackModel {
    /// The state index of an observation, `natural` marking a two-card ace + ten; `None` for a
    /// sum outside 4..=21 or a showing card outside 1..=10.
    pub fn index(obs: BlackjackObs, natural: bool) -> Option<usize> {
        let (s, d) = (obs.player_sum, obs.dealer_showing);
        if !(4..=21).contains(&s) || !(1..=10).contains(&d) {
            return None;
        }
        if natural {
            return Some(360 + usize::from(d - 1));
        }
        Some((usize::from(s - 4) * 10 + usize::from(d - 1)) * 2 + usize::from(obs.usable_ace))
    }

    /// The observation (and natural flag) of a non-terminal state index.
    pub fn obs_of(index: usize) -> Option<(BlackjackObs, bool)> {
        if index < 360 {
            Some((
                BlackjackObs {
                    player_sum: (index / 20 + 4) as u8,
                    dealer_showing: ((index / 2) % 10 + 1) as u8,
                    usable_ace: index % 2 == 1,
                },
                false,
            ))
        } else if index < TERMINAL {
            Some((
                BlackjackObs {
                    player_sum: 21,
                    dealer_showing: (index - 360 + 1) as u8,
                    usable_ace: true,
                },
                true,
            ))
        } else {
            None
        }
    }

    /// The distribution of the start state: (state index, probability), summing to 1.
    pub fn start_distribution() -> Vec<(usize, f64)> {
        let mut p = vec![0.0; MODEL_STATES];
        for d in 1..=10u8 {
            for a in 1..=10u8 {
                for b in 1..=10u8 {
                    let hand = [a, b];
                    let obs = BlackjackObs {
                        player_sum: sum_hand(&hand) as u8,
                        dealer_showing: d,
                        usable_ace: usable_ace(&hand),
                    };
                    if let Some(i) = Self::index(obs, is_natural(&hand)) {
                        p[i] += card_prob(d) * card_prob(a) * card_prob(b);
                    }
                }
            }
        }
        p.into_iter()
            .enumerate()
            .filter(|&(_, q)| q > 0.0)
            .collect()
    }

    /// Builds the model.
    pub fn new() -> Result<Self> {
        let dealer: Vec<[f64; 7]> = (1..=10).map(dealer_outcomes).collect();
        let terminal = (0..MODEL_STATES)
            .map(|i| match Self::obs_of(i) {
                Some((o, _)) => o.usable_ace && o.player_sum < 12,
                None => true,
            })
            .collect();
        let mdp = TabularMdp::from_fn(MODEL_STATES, 2, terminal, |i, a| {
            let Some((o, natural)) = Self::obs_of(i) else {
                return vec![];
            };
            let p = u32::from(o.player_sum);
            if a == 0 {
                // Stick: the reward distribution over the dealer's outcomes.
                let outcomes = &dealer[usize::from(o.dealer_showing - 1)];
                let mut by_reward = [0.0; 3];
                if natural {
                    // A natural draws with a dealer natural and wins otherwise; the win is the
                    // complement so that the two sum to 1 without rounding past it.
                    by_reward[1] = outcomes[5];
                    by_reward[2] = 1.0 - outcomes[5];
                } else {
                    for (k, &q) in outcomes.iter().enumerate() {
                        let r = match k {
                            6 => 1.0,
                            5 => cmp(p, 21),
                            _ => cmp(p, 17 + k as u32),
                        };
                        by_reward[(r + 1.0) as usize] += q;
                    }
                }
                by_reward
                    .iter()
                    .enumerate()
                    .filter(|&(_, &q)| q > 0.0)
                    .map(|(k, &q)| Transition {
                        prob: q,
                        next: TERMINAL,
                        reward: k as f64 - 1.0,
                        done: true,
                    })
                    .collect()
            } else {
                // Hit: one card.
                (1..=10u8)
                    .map(|c| {
                        let c32 = u32::from(c);
                        let (sum, ace) = if o.usable_ace {
                            if p + c32 <= 21 {
                                (p + c32, true)
                            } else {
                                (p + c32 - 10, false)
                            }
                        } else if c == 1 && p + 11 <= 21 {
                            (p + 11, true)
                        } else {
                            (p + c32, false)
                        };
                        let prob = card_prob(c);
                        if sum > 21 {
                            Transition {
                                prob,
                                next: TERMINAL,
                                reward: -1.0,
                                done: true,
                            }
                        } else {
                            let next = BlackjackObs {
                                player_sum: sum as u8,
                                dealer_showing: o.dealer_showing,
                                usable_ace: ace,
                            };
                            Transition {
                                prob,
                                next: Self::index(next, false).unwrap_or(TERMINAL),
                                reward: 0.0,
                                done: false,
                            }
                        }
                    })
                    .collect()
            }
        })?;
        Ok(BlackjackModel { mdp })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dealer_outcomes_are_a_distribution() {
        for d in 1..=10 {
            let o = dealer_outcomes(d);
            assert!((o.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{d}: {o:?}");
        }
        // A showing ten is a natural exactly when the hidden card is an ace.
        assert!((dealer_outcomes(10)[5] - 1.0 / 13.0).abs() < 1e-15);
        assert_eq!(dealer_outcomes(5)[5], 0.0);
    }

    #[test]
    fn natural_beats_three_card_21_and_draws_with_a_natural() {
        // Dealer 10 + 6, then 5: three-card 21. Player natural.
        let mut env = Blackjack::scripted(vec![10, 6, 1, 10, 5]).unwrap();
        let mut rng = crate::rng::stream(0, "test");
        env.reset(&mut rng).unwrap();
        assert_eq!(env.step(0).unwrap().reward, 1.0);
        let mut env = Blackjack::scripted(vec![1, 10, 10, 1]).unwrap();
        env.reset(&mut rng).unwrap();
        assert_eq!(env.step(0).unwrap().reward, 0.0);
    }
}
