//! Real-time plumbing: the shared clock, absolute-time sleeps and what the OS grants a thread.
//!
//! Every timestamp in rmc is `CLOCK_MONOTONIC` in nanoseconds ([`now_ns`]), shared by all
//! processes of the host. Requests for real-time treatment ([`request_realtime`]) never fail
//! hard: they report what was actually granted, so that the caller can warn or refuse.

pub mod alloc;
pub mod budget;

use std::fmt;

/// `CLOCK_MONOTONIC` now, ns.
#[inline]
pub fn now_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// The windows `(spin_after, wake_early)` of a hybrid wait (sleep until `wake_early` before the
/// expected arrival, spin until `spin_after` past it, then block), in ns, cut to at most half
/// and a quarter of the period, so that the thread spins at most three quarters of it.
/// A SCHED_FIFO thread that spins (nearly) all of every period is throttled by the kernel
/// (`sched_rt_runtime_us`, 95 % by default) and then stalls for milliseconds. A period of 0
/// (lockstep) keeps them as asked.
#[inline]
pub fn hybrid_spin_windows(period_ns: u64, spin_after_ns: u64, wake_early_ns: u64) -> (u64, u64) {
    if period_ns == 0 {
        return (spin_after_ns, wake_early_ns);
    }
    (spin_after_ns.min(period_ns / 2), wake_early_ns.min(period_ns / 4))
}

/// Sleeps until `CLOCK_MONOTONIC` reaches `deadline_ns` (`clock_nanosleep`, `TIMER_ABSTIME`),
/// retrying on signals. Returns at once if the deadline has passed.
#[inline]
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: `ts` is a valid timespec; a null remainder is allowed with TIMER_ABSTIME.
        let rc =
            unsafe { libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut()) };
        if rc != libc::EINTR {
            return;
        }
    }
}

/// What a real-time request asked for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct RealtimeRequest {
    /// SCHED_FIFO priority (1..=99); `None`: stay SCHED_OTHER.
    pub fifo_priority: Option<u8>,
    /// CPU to pin the calling thread to.
    pub cpu: Option<usize>,
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)`.
    pub lock_memory: bool,
}

/// What the OS actually granted.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct RealtimeGrant {
    /// SCHED_FIFO at this priority was granted.
    pub fifo_priority: Option<u8>,
    /// The thread is pinned to this CPU.
    pub cpu: Option<usize>,
    /// Memory is locked.
    pub memory_locked: bool,
    /// One line per refusal, with the OS's reason.
    pub refusals: Vec<String>,
    /// `/dev/cpu_dma_latency` is held at 0 µs (no deep C-states while the process runs), as
    /// cyclictest does. Asked with SCHED_FIFO; not having it is not a refusal.
    pub cpu_dma_latency_zero: bool,
}

impl RealtimeGrant {
    /// Whether everything asked for was granted.
    pub fn complete(&self, asked: &RealtimeRequest) -> bool {
        self.fifo_priority == asked.fifo_priority && self.cpu == asked.cpu && self.memory_locked == asked.lock_memory
    }
}

impl fmt::Display for RealtimeGrant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.fifo_priority {
            Some(p) => write!(f, "SCHED_FIFO priority {p}")?,
            None => write!(f, "SCHED_OTHER")?,
        }
        match self.cpu {
            Some(c) => write!(f, ", pinned to CPU {c}")?,
            None => write!(f, ", not pinned")?,
        }
        write!(f, ", memory {}", if self.memory_locked { "locked" } else { "not locked" })?;
        if self.cpu_dma_latency_zero {
            write!(f, ", cpu_dma_latency 0 µs")?;
        }
        Ok(())
    }
}

/// Why a real-time request was not granted.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RtError {
    /// The OS refused the call `what` (`sched_setaffinity`, `pthread_setschedparam`, …) for
    /// the reason `source` (its errno: `EPERM` without the capability, `EINVAL`, …).
    #[error("{what}: {source}")]
    Refused {
        /// The system call or file.
        what: &'static str,
        /// The OS's reason.
        #[source]
        source: std::io::Error,
    },
    /// The CPU index is not one of this machine's.
    #[error("CPU {cpu} does not exist ({online} CPUs online)")]
    BadCpu {
        /// The CPU asked for.
        cpu: usize,
        /// CPUs online (`sysconf(_SC_NPROCESSORS_ONLN)`).
        online: usize,
    },
    /// The SCHED_FIFO priority is outside what the OS accepts.
    #[error("priority {priority} is not valid for SCHED_FIFO ({reason})")]
    BadPriority {
        /// The priority asked for.
        priority: u8,
        /// The accepted range or the library's reason.
        reason: String,
    },
}

impl RtError {
    /// The calling thread's last OS error, refused in `what`.
    fn last_os(what: &'static str) -> RtError {
        RtError::Refused { what, source: std::io::Error::last_os_error() }
    }
}

/// CPUs online (`sysconf(_SC_NPROCESSORS_ONLN)`), at least 1.
pub fn cpus_online() -> usize {
    // SAFETY: plain libc query without pointers.
    let n = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) };
    if n > 0 { n as usize } else { 1 }
}

fn errno_text() -> String {
    std::io::Error::last_os_error().to_string()
}

/// Applies `req` to the calling thread (and `mlockall` to the process) and reports what was
/// granted; a refusal is recorded, never fatal.
pub fn request_realtime(req: &RealtimeRequest) -> RealtimeGrant {
    let mut g = RealtimeGrant::default();
    if req.lock_memory {
        // SAFETY: plain syscall with flag arguments.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
            g.memory_locked = true;
        } else {
            g.refusals.push(format!("mlockall refused: {}", errno_text()));
        }
    }
    if let Some(cpu) = req.cpu {
        match pin_to_cpu(cpu) {
            Ok(()) => g.cpu = Some(cpu),
            Err(e) => g.refusals.push(format!("affinity to CPU {cpu} refused: {e}")),
        }
    }
    if let Some(p) = req.fifo_priority {
        match set_fifo(p) {
            Ok(()) => g.fifo_priority = Some(p),
            Err(e) => g.refusals.push(format!("SCHED_FIFO priority {p} refused: {e}")),
        }
    }
    if req.fifo_priority.is_some() {
        g.cpu_dma_latency_zero = hold_cpu_dma_latency_zero().is_ok();
    }
    // Report what the thread really has, not what we believe we set.
    g.fifo_priority = current_fifo_priority();
    g
}

/// Asks the kernel's PM QoS for a CPU wake-up latency of 0 µs for as long as this process
/// lives (writes 0 to `/dev/cpu_dma_latency` and keeps the file open), so that an idle CPU does
/// not sink into a deep C-state between cycles. Idempotent (the first outcome is kept).
pub fn hold_cpu_dma_latency_zero() -> Result<(), RtError> {
    use std::io::Write;
    // The error is kept as its errno (an io::Error is not Clone) and rebuilt per call.
    static HELD: std::sync::OnceLock<Result<std::fs::File, (std::io::ErrorKind, Option<i32>)>> =
        std::sync::OnceLock::new();
    let held = HELD.get_or_init(|| {
        let keep = |e: std::io::Error| (e.kind(), e.raw_os_error());
        let mut f = std::fs::OpenOptions::new().write(true).open("/dev/cpu_dma_latency").map_err(keep)?;
        f.write_all(&0i32.to_ne_bytes()).map_err(keep)?;
        Ok(f)
    });
    match held {
        Ok(_) => Ok(()),
        Err((kind, errno)) => Err(RtError::Refused {
            what: "/dev/cpu_dma_latency",
            source: errno.map_or_else(|| std::io::Error::from(*kind), std::io::Error::from_raw_os_error),
        }),
    }
}

/// Keeps the calling thread (and the threads it spawns from now on) off `cpu`, so that a
/// control thread pinned there has its CPU to itself. A no-op with fewer than two CPUs.
pub fn avoid_cpu(cpu: usize) -> Result<(), RtError> {
    let count = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    if count < 2 {
        return Ok(());
    }
    // SAFETY: cpu_set_t is plain data; the indexes stay below CPU_SETSIZE.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Err(RtError::last_os("sched_getaffinity"));
        }
        libc::CPU_CLR(cpu.min(libc::CPU_SETSIZE as usize - 1), &mut set);
        if libc::CPU_COUNT(&set) == 0 {
            return Ok(());
        }
        if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
            return Err(RtError::last_os("sched_setaffinity"));
        }
    }
    Ok(())
}

/// Pins the calling thread to `cpu`. A CPU the kernel does not know (`EINVAL` for an index
/// past the online CPUs) is [`RtError::BadCpu`].
pub fn pin_to_cpu(cpu: usize) -> Result<(), RtError> {
    let online = cpus_online();
    if cpu >= libc::CPU_SETSIZE as usize {
        return Err(RtError::BadCpu { cpu, online });
    }
    // SAFETY: cpu_set_t is plain data; CPU_SET indexes within CPU_SETSIZE (checked above).
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
            let e = RtError::last_os("sched_setaffinity");
            if cpu >= online
                && matches!(&e, RtError::Refused { source, .. } if source.raw_os_error() == Some(libc::EINVAL))
            {
                return Err(RtError::BadCpu { cpu, online });
            }
            return Err(e);
        }
    }
    Ok(())
}

/// Switches the calling thread to SCHED_FIFO at `priority`.
pub fn set_fifo(priority: u8) -> Result<(), RtError> {
    use thread_priority::{
        Error, RealtimeThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue, ThreadSchedulePolicy,
        set_thread_priority_and_policy, thread_native_id,
    };
    let value = ThreadPriorityValue::try_from(priority)
        .map_err(|reason| RtError::BadPriority { priority, reason: reason.to_string() })?;
    set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Crossplatform(value),
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
    )
    .map_err(|e| match e {
        Error::OS(errno) => {
            RtError::Refused { what: "pthread_setschedparam", source: std::io::Error::from_raw_os_error(errno) }
        }
        other => RtError::BadPriority { priority, reason: other.to_string() },
    })
}

/// The calling thread's SCHED_FIFO priority, if it runs under SCHED_FIFO.
pub fn current_fifo_priority() -> Option<u8> {
    // SAFETY: pthread_self is always valid; the out-parameters are valid pointers.
    unsafe {
        let mut policy = 0;
        let mut param: libc::sched_param = std::mem::zeroed();
        if libc::pthread_getschedparam(libc::pthread_self(), &mut policy, &mut param) != 0 {
            return None;
        }
        (policy == libc::SCHED_FIFO).then_some(param.sched_priority as u8)
    }
}

/// Touches `bytes` of stack so that the pages are mapped before the first real-time cycle.
#[inline(never)]
pub fn prefault_stack(bytes: usize) {
    const CHUNK: usize = 4096;
    fn touch(depth: usize) -> u8 {
        let buf = [0u8; CHUNK];
        let b = std::hint::black_box(&buf)[depth % CHUNK];
        if depth == 0 { b } else { b.wrapping_add(touch(depth - 1)) }
    }
    std::hint::black_box(touch(bytes / CHUNK));
}

/// Minor and major page faults of the calling thread so far (`getrusage(RUSAGE_THREAD)`).
pub fn thread_page_faults() -> (u64, u64) {
    // SAFETY: `ru` is a valid out-parameter.
    unsafe {
        let mut ru: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_THREAD, &mut ru);
        (ru.ru_minflt as u64, ru.ru_majflt as u64)
    }
}

/// The kernel's real-time throttling: `(sched_rt_runtime_us, sched_rt_period_us)`.
pub fn rt_throttling() -> Option<(i64, i64)> {
    let read = |p: &str| std::fs::read_to_string(p).ok()?.trim().parse::<i64>().ok();
    Some((read("/proc/sys/kernel/sched_rt_runtime_us")?, read("/proc/sys/kernel/sched_rt_period_us")?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clock_advances_and_sleep_until_waits() {
        let t0 = now_ns();
        sleep_until_ns(t0 + 2_000_000);
        let t1 = now_ns();
        assert!(t1 >= t0 + 2_000_000, "slept {} ns", t1 - t0);
        sleep_until_ns(t0); // in the past: returns at once
    }

    #[test]
    fn realtime_request_reports_what_was_granted() {
        let req = RealtimeRequest { fifo_priority: None, cpu: Some(0), lock_memory: false };
        let g = std::thread::spawn(move || request_realtime(&req)).join().unwrap();
        assert_eq!(g.cpu, Some(0), "{:?}", g.refusals);
        assert!(g.to_string().contains("pinned to CPU 0"));
        let bad = RealtimeRequest { fifo_priority: None, cpu: Some(100_000), lock_memory: false };
        let g = request_realtime(&bad);
        assert_eq!(g.cpu, None);
        assert!(g.refusals[0].contains("CPU 100000"));
        prefault_stack(64 * 1024);
    }

    #[test]
    fn refusals_are_typed() {
        let e = std::thread::spawn(|| pin_to_cpu(100_000)).join().unwrap().unwrap_err();
        assert!(matches!(e, RtError::BadCpu { cpu: 100_000, online } if online == cpus_online()), "{e:?}");
        assert!(e.to_string().starts_with("CPU 100000 does not exist ("), "{e}");
        let e = std::thread::spawn(|| set_fifo(200)).join().unwrap().unwrap_err();
        assert!(matches!(e, RtError::BadPriority { priority: 200, .. }), "{e:?}");
        let refused =
            RtError::Refused { what: "pthread_setschedparam", source: std::io::Error::from_raw_os_error(libc::EPERM) };
        assert_eq!(refused.to_string(), "pthread_setschedparam: Operation not permitted (os error 1)");
    }
}
