//! Instances share no mutable state: 64 instances (both models) stepped from 8 threads
//! give, bit-for-bit, what stepping them one after another gives — also when instances
//! move from thread to thread between steps.
//!
//! Truth: docs/contract.md, section "Behaviour" (many instances, stepped from different
//! threads or moving between threads, each give exactly what they give alone) and FMI 2.0
//! §2.1.5 (canBeInstantiatedOnlyOncePerProcess = false: instances are independent).

mod host;

use host::*;

const INSTANCES: usize = 64;
const THREADS: usize = 8;
const STEPS: usize = 240;
const PHASES: usize = 6;

/// What an instance computed after each step.
type Trace = Vec<Vec<u64>>;

/// Instance `i`: model `i mod 2`, its own input amplitude, its own step size.
fn make(i: usize) -> (Host, f64) {
    let all = models();
    let m = &all[i % all.len()];
    let host = Host::initialized(m, 0.0, None);
    (host, H * (1.0 + 0.01 * (i % 7) as f64))
}

/// Steps `n` times, recording what the instance computes after each step.
fn advance(host: &Host, i: usize, h: f64, n: usize, trace: &mut Trace) {
    trace.extend(host.run_computed(n, h, i));
}

/// The reference: every instance alone, one after another, on this thread.
fn sequential() -> Vec<(Trace, Vec<u8>)> {
    (0..INSTANCES)
        .map(|i| {
            let (host, h) = make(i);
            let mut trace = Vec::new();
            advance(&host, i, h, STEPS, &mut trace);
            (trace, host.serialize())
        })
        .collect()
}

#[test]
fn sixty_four_instances_on_eight_threads_equal_sequential_bit_for_bit() {
    let reference = sequential();
    // Each thread creates its 8 instances and steps them in turn, one step each.
    let results: Vec<Vec<(usize, Trace, Vec<u8>)>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..THREADS)
            .map(|t| {
                scope.spawn(move || {
                    let mine: Vec<usize> = (0..INSTANCES).filter(|i| i % THREADS == t).collect();
                    let hosts: Vec<(Host, f64)> = mine.iter().map(|&i| make(i)).collect();
                    let mut traces = vec![Vec::new(); mine.len()];
                    for _ in 0..STEPS {
                        for (k, (host, h)) in hosts.iter().enumerate() {
                            advance(host, mine[k], *h, 1, &mut traces[k]);
                        }
                    }
                    mine.iter()
                        .zip(hosts.iter().zip(traces))
                        .map(|(&i, ((host, _), trace))| (i, trace, host.serialize()))
                        .collect()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("a stepping thread panicked")).collect()
    });
    let mut seen = 0;
    for (i, trace, bytes) in results.into_iter().flatten() {
        assert!(trace == reference[i].0, "instance {i}: outputs differ from the sequential run");
        assert_eq!(bytes, reference[i].1, "instance {i}: final state differs from the sequential run");
        seen += 1;
    }
    assert_eq!(seen, INSTANCES);
    println!("{INSTANCES} instances × {STEPS} steps on {THREADS} threads: bit-for-bit equal to sequential");
}

#[test]
fn instances_moving_between_threads_equal_sequential_bit_for_bit() {
    let reference = sequential();
    // Groups of 8 instances; in each phase group g runs on a new thread, so every
    // instance is stepped by PHASES different OS threads, concurrently with the others.
    let mut groups: Vec<Vec<(usize, Host, f64, Trace)>> = (0..THREADS)
        .map(|g| {
            (0..INSTANCES)
                .filter(|i| i % THREADS == g)
                .map(|i| {
                    let (host, h) = make(i);
                    (i, host, h, Vec::new())
                })
                .collect()
        })
        .collect();
    for phase in 0..PHASES {
        let n = STEPS / PHASES;
        groups = std::thread::scope(|scope| {
            let handles: Vec<_> = groups
                .into_iter()
                .map(|mut group| {
                    scope.spawn(move || {
                        for _ in 0..n {
                            for (i, host, h, trace) in group.iter_mut() {
                                advance(host, *i, *h, 1, trace);
                            }
                        }
                        group
                    })
                })
                .collect();
            let mut back: Vec<_> = handles.into_iter().map(|h| h.join().expect("a stepping thread panicked")).collect();
            back.rotate_left(1 + phase % (THREADS - 1));
            back
        });
    }
    for (i, host, _, trace) in groups.into_iter().flatten() {
        assert!(trace == reference[i].0, "instance {i}: outputs differ after moving between threads");
        assert_eq!(host.serialize(), reference[i].1, "instance {i}: final state differs");
    }
}
