use enclosure::Interval;
use std::time::Instant;
fn main() {
    let n = 1000usize;
    let xs: Vec<Interval> = (0..n).map(|i| Interval::centered(0.5 + i as f64 * 1e-3, 1e-3)).collect();
    let ys: Vec<Interval> = (0..n).map(|i| Interval::centered(-0.7 + i as f64 * 1e-3, 2e-3)).collect();
    let reps = 20000;
    let t = Instant::now();
    let mut acc = Interval::ZERO;
    for _ in 0..reps {
        for i in 0..n {
            acc += xs[i] * ys[i];
        }
        acc = std::hint::black_box(acc);
    }
    let dt = t.elapsed().as_secs_f64() / (reps * n) as f64;
    println!("mul+add: {:.2} ns  {:?}", dt * 1e9, acc);
    let t = Instant::now();
    let mut z = vec![Interval::ZERO; n];
    for _ in 0..reps {
        for i in 0..n {
            z[i] = xs[i] * ys[i];
        }
        std::hint::black_box(&mut z);
    }
    println!("mul (independent): {:.2} ns", t.elapsed().as_secs_f64() / (reps * n) as f64 * 1e9);
    let t = Instant::now();
    for _ in 0..reps {
        for i in 0..n {
            z[i] = xs[i] + ys[i];
        }
        std::hint::black_box(&mut z);
    }
    println!("add (independent): {:.2} ns", t.elapsed().as_secs_f64() / (reps * n) as f64 * 1e9);
    let t = Instant::now();
    let mut s = 0.0f64;
    for _ in 0..reps {
        for i in 0..n {
            s += xs[i].lo().next_up();
        }
        s = std::hint::black_box(s);
    }
    println!("next_up: {:.2} ns", t.elapsed().as_secs_f64() / (reps * n) as f64 * 1e9);
}
