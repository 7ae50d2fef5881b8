"""rlbook's seeded random streams (`src/rng.rs`) in plain Python, so that a peer can start its
evaluation episodes from exactly the states rlbook's evaluation starts from.

rlbook's stream for (seed, name) is rand_chacha 0.10's `ChaCha8Rng::seed_from_u64(seed)` (the
32-byte key from rand_core's PCG32 expansion of the seed) with `set_stream(FNV-1a(name))`; an
f64 draw is rand 0.10's `random::<f64>()`: the top 53 bits of the next u64 (two u32 words, low
first) times 2^-53. Written from the ChaCha definition (D. J. Bernstein) and those crates'
documented behaviour; `dqn_sb3.py` checks it against rlbook's committed 13.7.2 baselines before
it trains.
"""

M32 = 0xFFFFFFFF
M64 = (1 << 64) - 1
# "expand 32-byte k"
SIGMA = [0x61707865, 0x3320646E, 0x79622D32, 0x6B206574]


def _pcg32(state):
    """One step of rand_core's seed expander: the new state and its 32-bit output."""
    state = (state * 0x5851F42D4C957F2D + 0xA17654E46FBE17F3) & M64
    xorshifted = (((state >> 18) ^ state) >> 27) & M32
    rot = state >> 59
    return state, ((xorshifted >> rot) | (xorshifted << ((32 - rot) & 31))) & M32


def _rotl(v, c):
    return ((v << c) & M32) | (v >> (32 - c))


def chacha_block(key, counter, stream, double_rounds=4):
    """The 16 output words of one ChaCha block (64-bit counter, 64-bit stream id); 4 double
    rounds is ChaCha8."""
    s = SIGMA + list(key) + [counter & M32, counter >> 32, stream & M32, stream >> 32]
    x = list(s)

    def quarter(a, b, c, d):
        x[a] = (x[a] + x[b]) & M32
        x[d] = _rotl(x[d] ^ x[a], 16)
        x[c] = (x[c] + x[d]) & M32
        x[b] = _rotl(x[b] ^ x[c], 12)
        x[a] = (x[a] + x[b]) & M32
        x[d] = _rotl(x[d] ^ x[a], 8)
        x[c] = (x[c] + x[d]) & M32
        x[b] = _rotl(x[b] ^ x[c], 7)

    for _ in range(double_rounds):
        quarter(0, 4, 8, 12)
        quarter(1, 5, 9, 13)
        quarter(2, 6, 10, 14)
        quarter(3, 7, 11, 15)
        quarter(0, 5, 10, 15)
        quarter(1, 6, 11, 12)
        quarter(2, 7, 8, 13)
        quarter(3, 4, 9, 14)
    return [(a + b) & M32 for a, b in zip(x, s)]


def stream_id(name):
    """FNV-1a (64-bit) over the name's bytes: rlbook's stream number for a component."""
    h = 0xCBF29CE484222325
    for b in name.encode():
        h = ((h ^ b) * 0x100000001B3) & M64
    return h


class Stream:
    """rlbook's `rng::stream(seed, name)`: the same words, in the same order."""

    def __init__(self, seed, name):
        state = seed & M64
        self.key = []
        for _ in range(8):
            state, word = _pcg32(state)
            # The seed bytes are the words' little-endian bytes, read back as little-endian words.
            self.key.append(word)
        self.stream = stream_id(name)
        self.counter = 0
        self.words = []

    def next_u32(self):
        """The next 32-bit word of the keystream."""
        if not self.words:
            self.words = chacha_block(self.key, self.counter, self.stream)[::-1]
            self.counter += 1
        return self.words.pop()

    def next_u64(self):
        """Two words, the first the low half (the keystream is contiguous, so a u64 that
        straddles rand_chacha's 4-block buffer is the same)."""
        lo = self.next_u32()
        return (self.next_u32() << 32) | lo

    def uniform(self):
        """rand's `random::<f64>()`: uniform on [0, 1) with 53 random bits."""
        return (self.next_u64() >> 11) * (1.0 / (1 << 53))
