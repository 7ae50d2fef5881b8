//! CPU time and arithmetic charged to accounts, so that work sharing one thread pool can still
//! say what each part of it cost.
//!
//! `rlbook regenerate` runs every reproduction's jobs on one pool at once, so a reproduction's
//! wall time no longer tells its cost. Each reproduction gets an [`Account`]; whatever a thread
//! does inside [`charge`] is added to that account, and work started from inside it (the seeds
//! of [`crate::seeds::run_parallel`]) is charged to the same account on whichever thread runs
//! it ([`current`] carries the account across). Charges nest exclusively: a thread that picks up
//! another account's job while waiting inside a charge pauses the outer account until the inner
//! job returns, so no CPU second is counted twice.
//!
//! The clock is the calling thread's CPU clock (`CLOCK_THREAD_CPUTIME_ID`); on systems without
//! one every account's time stays at zero. The arithmetic is the matrix products' floating-point
//! operations, counted exactly from each product's shape by the kernels ([`add_flops`]): a
//! multiply and an add per term, separate or fused. The element-wise work around them is
//! counted by kind ([`Elementwise`], [`add_elements`]): elements through each activation and
//! its gradient, parameters through each optimiser step and the gradient-norm clip, steps of
//! each environment the deep reproductions train on; losses, heads and the loops' own
//! bookkeeping are not counted. The heap is the bytes
//! allocated and freed while a charge is open, with their peak, counted by the [`Counting`]
//! allocator where the program installs it (see [`heap`]).

pub mod alone;
mod heap;
pub mod rates;

pub use heap::Counting;

use std::cell::{Cell, RefCell};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// How a matrix product adds its terms (the two have different peak rates).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Arith {
    /// A multiply, then an add (two roundings).
    Separate,
    /// One fused multiply-add.
    Fused,
}

/// A kind of element-wise work whose elements are counted ([`add_elements`]), so that the
/// roofline bound can charge each at its own measured rate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Elementwise {
    /// Elements through the tanh activation of a network's layer (forward).
    Tanh,
    /// Elements through the ReLU activation (forward).
    Relu,
    /// Elements through tanh's gradient, `dy·(1 − y²)` (backward).
    TanhGrad,
    /// Elements through ReLU's gradient (backward).
    ReluGrad,
    /// Parameters updated by one Adam step.
    Adam,
    /// Parameters updated by one RMSprop step.
    RmsProp,
    /// Gradient elements through one gradient-norm clip (the norm and the scaling), the
    /// squares summed in one running sum.
    GradNorm,
    /// The same, the squares summed in eight interleaved sums (PPO's order).
    GradNormInterleaved,
    /// Steps of CartPole-v1.
    CartPoleStep,
    /// Steps of MountainCar-v0.
    MountainCarStep,
    /// Steps of Pendulum-v1.
    PendulumStep,
}

impl Elementwise {
    /// Every kind, in order.
    pub const ALL: [Elementwise; 11] = [
        Elementwise::Tanh,
        Elementwise::Relu,
        Elementwise::TanhGrad,
        Elementwise::ReluGrad,
        Elementwise::Adam,
        Elementwise::RmsProp,
        Elementwise::GradNorm,
        Elementwise::GradNormInterleaved,
        Elementwise::CartPoleStep,
        Elementwise::MountainCarStep,
        Elementwise::PendulumStep,
    ];

    /// The kind's name in `results/perf/sections.json` and on the performance page.
    pub fn name(self) -> &'static str {
        match self {
            Elementwise::Tanh => "tanh",
            Elementwise::Relu => "relu",
            Elementwise::TanhGrad => "tanh_grad",
            Elementwise::ReluGrad => "relu_grad",
            Elementwise::Adam => "adam",
            Elementwise::RmsProp => "rmsprop",
            Elementwise::GradNorm => "grad_norm",
            Elementwise::GradNormInterleaved => "grad_norm_interleaved",
            Elementwise::CartPoleStep => "cartpole_step",
            Elementwise::MountainCarStep => "mountaincar_step",
            Elementwise::PendulumStep => "pendulum_step",
        }
    }

    /// The kind of a [`Elementwise::name`].
    pub fn from_name(name: &str) -> Option<Elementwise> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// How many kinds of [`Elementwise`] work there are.
const KINDS: usize = Elementwise::ALL.len();

/// Running totals of CPU time and matrix-product FLOPs, shared by every thread that works for
/// them.
#[derive(Debug, Clone, Default)]
pub struct Account(Arc<Totals>);

#[derive(Debug, Default)]
struct Totals {
    nanos: AtomicU64,
    flops: [AtomicU64; 2],
    elements: [AtomicU64; KINDS],
    /// Calls by `[m, k, n, transposed]`, `transposed` 1 where the left operand was given
    /// transposed ([`add_product`]).
    products: Mutex<BTreeMap<[u64; 4], u64>>,
    heap: heap::Heap,
}

impl Account {
    /// A new account at zero.
    pub fn new() -> Self {
        Self::default()
    }

    /// The CPU time charged so far.
    pub fn total(&self) -> Duration {
        Duration::from_nanos(self.0.nanos.load(Ordering::Relaxed))
    }

    /// The matrix-product FLOPs of `arith` charged so far.
    pub fn flops(&self, arith: Arith) -> u64 {
        self.0.flops[arith as usize].load(Ordering::Relaxed)
    }

    /// The elements of each kind of element-wise work charged so far, by [`Elementwise::name`]
    /// (kinds with none left out).
    pub fn elements(&self) -> BTreeMap<&'static str, u64> {
        Elementwise::ALL
            .into_iter()
            .zip(&self.0.elements)
            .map(|(k, n)| (k.name(), n.load(Ordering::Relaxed)))
            .filter(|(_, n)| *n > 0)
            .collect()
    }

    /// How many matrix products of each shape `[m, k, n]` (an `m × k` by `k × n` product) were
    /// charged so far: what the roofline bound of the account's work is made from.
    pub fn products(&self) -> BTreeMap<[u64; 3], u64> {
        let mut out = BTreeMap::new();
        for ([m, k, n, _], calls) in self
            .0
            .products
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .iter()
        {
            *out.entry([*m, *k, *n]).or_insert(0) += calls;
        }
        out
    }

    /// Of [`Account::products`], how many of each shape had the left operand given transposed
    /// (a dense layer's weight gradient, `nn::kernels::gemm_at_acc`), which runs other code at
    /// another speed; shapes with none left out.
    pub fn transposed_products(&self) -> BTreeMap<[u64; 3], u64> {
        self.0
            .products
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .iter()
            .filter(|([.., t], _)| *t == 1)
            .map(|([m, k, n, _], calls)| ([*m, *k, *n], *calls))
            .collect()
    }

    /// The most heap bytes live at once under this account (0 where the [`Counting`]
    /// allocator is not installed).
    pub fn heap_peak_bytes(&self) -> u64 {
        self.0.heap.peak()
    }

    /// Heap bytes allocated minus freed under this account so far (negative if it freed
    /// blocks allocated under another account).
    pub fn heap_live_bytes(&self) -> i64 {
        self.0.heap.live()
    }

    fn heap_ptr(account: Option<&Account>) -> *const heap::Heap {
        account.map_or(std::ptr::null(), |a| &a.0.heap as *const heap::Heap)
    }
}

thread_local! {
    /// FLOPs done on this thread since the last settlement, by [`Arith`].
    static FLOPS: Cell<[u64; 2]> = const { Cell::new([0; 2]) };
}

/// Counts `n` floating-point operations of `arith` on this thread, for the open charge (the
/// kernels call it once per product, with `2·m·k·n`).
#[inline]
pub fn add_flops(arith: Arith, n: u64) {
    FLOPS.with(|f| {
        let mut v = f.get();
        v[arith as usize] += n;
        f.set(v);
    });
}

thread_local! {
    /// Element-wise work done on this thread since the last settlement, by kind: a cell per
    /// kind, so that counting one touches one word (an environment step costs a few hundred
    /// instructions, and copying the whole array twice would add a tenth to it).
    static ELEMENTS: [Cell<u64>; KINDS] = const { [const { Cell::new(0) }; KINDS] };
}

/// Counts `n` elements of `kind` on this thread, for the open charge (the activation,
/// optimiser and environment code calls it once per pass or step).
#[inline]
pub fn add_elements(kind: Elementwise, n: u64) {
    ELEMENTS.with(|e| {
        let c = &e[kind as usize];
        c.set(c.get() + n);
    });
}

thread_local! {
    /// Matrix products done on this thread since the last settlement: shape and calls. A list,
    /// not a map: a network runs a handful of shapes over and over, found in a few compares.
    static PRODUCTS: RefCell<Vec<([u64; 4], u64)>> = const { RefCell::new(Vec::new()) };
}

/// Counts one `m × k` by `k × n` product of `arith` on this thread, for the open charge: its
/// FLOPs ([`add_flops`], `2·m·k·n`) and its shape, with whether its left operand was given
/// transposed (the kernels call it once per product).
#[inline]
pub fn add_product(arith: Arith, m: usize, k: usize, n: usize, transposed: bool) {
    add_flops(arith, 2 * (m * k * n) as u64);
    let shape = [m as u64, k as u64, n as u64, transposed as u64];
    PRODUCTS.with(|p| {
        let mut p = p.borrow_mut();
        match p.iter_mut().find(|(s, _)| *s == shape) {
            Some((_, calls)) => *calls += 1,
            None => p.push((shape, 1)),
        }
    });
}

/// One open charge on this thread: its account (none: time that belongs to nobody) and the
/// thread's CPU clock when it last resumed.
struct Open {
    account: Option<Account>,
    since: u64,
}

thread_local! {
    static OPEN: RefCell<Vec<Open>> = const { RefCell::new(Vec::new()) };
}

/// The account this thread is working for, if any: pass it to [`charge`] on the thread that
/// runs work started from here.
pub fn current() -> Option<Account> {
    OPEN.with(|o| o.borrow().last().and_then(|c| c.account.clone()))
}

/// Runs `f`, charging the CPU time this thread spends in it to `account` (nothing for `None`),
/// and pausing whatever charge was open on this thread meanwhile.
pub fn charge<T>(account: Option<&Account>, f: impl FnOnce() -> T) -> T {
    let now = thread_clock_nanos();
    OPEN.with(|o| {
        let mut o = o.borrow_mut();
        match o.last_mut() {
            Some(outer) => settle(outer, now),
            None => {
                FLOPS.with(|f| f.set([0; 2]));
                ELEMENTS.with(|e| e.iter().for_each(|c| c.set(0)));
                PRODUCTS.with(|p| p.borrow_mut().clear());
            }
        }
        o.push(Open {
            account: account.cloned(),
            since: now,
        });
        // The open charge holds the account, so its heap outlives the pointer.
        heap::set_current(Account::heap_ptr(account));
    });
    // The charge closes even when `f` unwinds, so an outer account is not paused for good.
    struct Close;
    impl Drop for Close {
        fn drop(&mut self) {
            let now = thread_clock_nanos();
            OPEN.with(|o| {
                let mut o = o.borrow_mut();
                let inner = o.pop();
                // Back to the outer heap before the inner account can be dropped (and its
                // own block freed).
                heap::set_current(Account::heap_ptr(o.last().and_then(|c| c.account.as_ref())));
                if let Some(outer) = o.last_mut() {
                    outer.since = now;
                }
                drop(o);
                if let Some(mut inner) = inner {
                    settle(&mut inner, now);
                }
            });
        }
    }
    let _close = Close;
    f()
}

/// Adds the time since `open` last resumed and the FLOPs, elements and products counted since
/// to its account.
fn settle(open: &mut Open, now: u64) {
    let flops = FLOPS.with(|f| f.replace([0; 2]));
    let elements: [u64; KINDS] = ELEMENTS.with(|e| std::array::from_fn(|i| e[i].replace(0)));
    let products = PRODUCTS.with(|p| std::mem::take(&mut *p.borrow_mut()));
    if let Some(a) = &open.account {
        a.0.nanos
            .fetch_add(now.saturating_sub(open.since), Ordering::Relaxed);
        for (total, n) in a.0.flops.iter().zip(flops) {
            total.fetch_add(n, Ordering::Relaxed);
        }
        for (total, n) in a.0.elements.iter().zip(elements) {
            total.fetch_add(n, Ordering::Relaxed);
        }
        if !products.is_empty() {
            let mut total = a.0.products.lock().unwrap_or_else(|e| e.into_inner());
            for (shape, calls) in products {
                *total.entry(shape).or_insert(0) += calls;
            }
        }
    }
    open.since = now;
}

#[cfg(any(target_os = "linux", target_os = "android"))]
fn thread_clock_nanos() -> u64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::ThreadCPUTime);
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

#[cfg(not(any(target_os = "linux", target_os = "android")))]
fn thread_clock_nanos() -> u64 {
    0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spin(d: Duration) {
        let start = thread_clock_nanos();
        let mut x = 0u64;
        while thread_clock_nanos() - start < d.as_nanos() as u64 {
            x = std::hint::black_box(x.wrapping_add(1));
        }
    }

    #[test]
    fn nested_charges_are_exclusive() {
        let (outer, inner) = (Account::new(), Account::new());
        charge(Some(&outer), || {
            spin(Duration::from_millis(20));
            assert!(current().is_some());
            charge(Some(&inner), || spin(Duration::from_millis(40)));
            spin(Duration::from_millis(20));
        });
        assert!(current().is_none());
        let (o, i) = (outer.total(), inner.total());
        assert!(i >= Duration::from_millis(40), "{i:?}");
        assert!(
            o >= Duration::from_millis(40) && o < Duration::from_millis(60),
            "{o:?}"
        );
    }

    #[test]
    fn flops_go_to_the_innermost_open_charge_only() {
        let (outer, inner) = (Account::new(), Account::new());
        add_flops(Arith::Fused, 1000);
        charge(Some(&outer), || {
            add_flops(Arith::Fused, 10);
            charge(Some(&inner), || add_flops(Arith::Separate, 7));
            add_flops(Arith::Fused, 5);
            charge(None, || add_flops(Arith::Fused, 100));
        });
        add_flops(Arith::Fused, 1000);
        assert_eq!(outer.flops(Arith::Fused), 15);
        assert_eq!(outer.flops(Arith::Separate), 0);
        assert_eq!(inner.flops(Arith::Separate), 7);
        assert_eq!(inner.flops(Arith::Fused), 0);
    }

    /// Element-wise work goes to the innermost open charge, by kind; kinds without any are
    /// left out, and names read back to their kinds.
    #[test]
    fn elements_go_to_the_innermost_open_charge_by_kind() {
        let (outer, inner) = (Account::new(), Account::new());
        add_elements(Elementwise::Adam, 1000);
        charge(Some(&outer), || {
            add_elements(Elementwise::Tanh, 64);
            charge(Some(&inner), || add_elements(Elementwise::CartPoleStep, 1));
            add_elements(Elementwise::Tanh, 64);
            charge(None, || add_elements(Elementwise::Adam, 5));
        });
        add_elements(Elementwise::Adam, 1000);
        assert_eq!(
            outer.elements().into_iter().collect::<Vec<_>>(),
            vec![("tanh", 128)]
        );
        assert_eq!(
            inner.elements().into_iter().collect::<Vec<_>>(),
            vec![("cartpole_step", 1)]
        );
        for k in Elementwise::ALL {
            assert_eq!(Elementwise::from_name(k.name()), Some(k));
        }
        assert_eq!(Elementwise::from_name("exp"), None);
    }

    /// Shapes go where their FLOPs go: to the innermost open charge, counted per shape, with
    /// the transposed ones also counted apart.
    #[test]
    fn products_are_counted_by_shape_in_the_innermost_open_charge() {
        let (outer, inner) = (Account::new(), Account::new());
        add_product(Arith::Fused, 9, 9, 9, false);
        charge(Some(&outer), || {
            add_product(Arith::Fused, 1, 256, 256, false);
            add_product(Arith::Fused, 1, 256, 256, true);
            charge(Some(&inner), || {
                add_product(Arith::Separate, 128, 64, 64, false)
            });
            add_product(Arith::Fused, 64, 4, 64, true);
            charge(None, || add_product(Arith::Fused, 2, 2, 2, false));
        });
        add_product(Arith::Fused, 9, 9, 9, false);
        let shapes = |a: &Account| a.products().into_iter().collect::<Vec<_>>();
        assert_eq!(shapes(&outer), vec![([1, 256, 256], 2), ([64, 4, 64], 1)]);
        assert_eq!(shapes(&inner), vec![([128, 64, 64], 1)]);
        let transposed = outer.transposed_products().into_iter().collect::<Vec<_>>();
        assert_eq!(transposed, vec![([1, 256, 256], 1), ([64, 4, 64], 1)]);
        assert!(inner.transposed_products().is_empty());
        assert_eq!(outer.flops(Arith::Fused), 2 * 131_072 + 2 * 64 * 4 * 64);
        assert_eq!(inner.flops(Arith::Separate), 2 * 128 * 64 * 64);
    }

    /// Calls the allocator directly (the library's tests do not install it globally).
    fn alloc(bytes: usize) -> (*mut u8, std::alloc::Layout) {
        use std::alloc::GlobalAlloc;
        let layout = std::alloc::Layout::from_size_align(bytes, 8).unwrap();
        // SAFETY: a non-zero size.
        let p = unsafe { Counting.alloc(layout) };
        assert!(!p.is_null());
        (p, layout)
    }

    fn free((p, layout): (*mut u8, std::alloc::Layout)) {
        use std::alloc::GlobalAlloc;
        // SAFETY: allocated by `alloc` with this layout.
        unsafe { Counting.dealloc(p, layout) }
    }

    #[test]
    fn heap_bytes_go_to_the_innermost_open_charge_with_their_peak() {
        let (outer, inner) = (Account::new(), Account::new());
        let nobody = alloc(1 << 20);
        charge(Some(&outer), || {
            let a = alloc(1000);
            charge(Some(&inner), || {
                let b = alloc(5000);
                let c = alloc(3000);
                free(b);
                free(c);
                let d = alloc(2000);
                free(d);
            });
            let e = alloc(500);
            free(a);
            free(e);
            // Freed under no charge: nobody's.
            charge(None, || free(alloc(7)));
        });
        free(nobody);
        assert_eq!(
            (outer.heap_peak_bytes(), outer.heap_live_bytes()),
            (1500, 0)
        );
        assert_eq!(
            (inner.heap_peak_bytes(), inner.heap_live_bytes()),
            (8000, 0)
        );
    }

    #[test]
    fn heap_of_other_threads_and_reallocations_is_counted() {
        use std::alloc::GlobalAlloc;
        let a = Account::new();
        charge(Some(&a), || {
            let held = alloc(2000);
            let acc = current();
            std::thread::scope(|s| {
                s.spawn(|| charge(acc.as_ref(), || free(alloc(3000))));
            });
            // Growing 100 to 400 bytes counts 400 live; shrinking to 50 leaves 50.
            let (p, layout) = alloc(100);
            // SAFETY: `p` is live with `layout`; the new sizes are non-zero.
            let p = unsafe { Counting.realloc(p, layout, 400) };
            assert_eq!(a.heap_live_bytes(), 2400);
            let grown = std::alloc::Layout::from_size_align(400, 8).unwrap();
            // SAFETY: as above.
            let p = unsafe { Counting.realloc(p, grown, 50) };
            assert_eq!(a.heap_live_bytes(), 2050);
            free((p, std::alloc::Layout::from_size_align(50, 8).unwrap()));
            free(held);
        });
        assert_eq!(a.heap_peak_bytes(), 5000);
        assert_eq!(a.heap_live_bytes(), 0);
    }

    #[test]
    fn work_on_other_threads_is_charged_through_current() {
        let a = Account::new();
        charge(Some(&a), || {
            let acc = current();
            std::thread::scope(|s| {
                s.spawn(|| charge(acc.as_ref(), || spin(Duration::from_millis(30))));
            });
        });
        assert!(a.total() >= Duration::from_millis(30), "{:?}", a.total());
    }
}
