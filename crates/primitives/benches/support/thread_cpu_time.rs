//! Criterion measurement of the benchmarking thread's CPU time (Linux
//! `CLOCK_THREAD_CPUTIME_ID`), shared by the benchmarks of several crates
//! (`#[path]`-included): the figure to quote on a shared, oversubscribed
//! machine.

use criterion::measurement::{Measurement, ValueFormatter, WallTime};

/// CPU time of the calling thread (Linux `CLOCK_THREAD_CPUTIME_ID`).
#[cfg(target_os = "linux")]
pub struct ThreadCpuTime(pub WallTime);

#[cfg(target_os = "linux")]
mod cpu_clock {
    #[repr(C)]
    struct Timespec {
        tv_sec: i64,
        tv_nsec: i64,
    }
    unsafe extern "C" {
        fn clock_gettime(clock: i32, tp: *mut Timespec) -> i32;
    }
    /// `CLOCK_THREAD_CPUTIME_ID` on Linux.
    const CLOCK_THREAD_CPUTIME_ID: i32 = 3;

    /// Nanoseconds of CPU time consumed by the calling thread.
    pub fn thread_cpu_ns() -> u64 {
        let mut ts = Timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `ts` is a valid, writable timespec (two 64-bit fields on
        // 64-bit Linux) and the clock id is a constant the kernel defines.
        let rc = unsafe { clock_gettime(CLOCK_THREAD_CPUTIME_ID, &mut ts) };
        assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
        ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
    }
}

#[cfg(target_os = "linux")]
impl Measurement for ThreadCpuTime {
    type Intermediate = u64;
    type Value = u64;
    fn start(&self) -> u64 {
        cpu_clock::thread_cpu_ns()
    }
    fn end(&self, start: u64) -> u64 {
        cpu_clock::thread_cpu_ns() - start
    }
    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }
    fn zero(&self) -> u64 {
        0
    }
    fn to_f64(&self, v: &u64) -> f64 {
        *v as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        // Values are nanoseconds, as for wall time.
        self.0.formatter()
    }
}
