//! Failed authentications counted per client address: beyond `--auth-failure-limit` in one
//! window of `--auth-failure-window-secs`, the address is answered 429 with `Retry-After`
//! until its window ends, whatever it sends. Secrets have 256 random bits, so guessing is
//! hopeless anyway; the limit keeps a guesser from costing a database lookup per request
//! and makes the attempt visible in the log.
//!
//! IPv6 addresses count by their /64 prefix, which one client usually holds whole. The
//! table is bounded: when it is full, expired windows are dropped, and if none has expired
//! it starts over (losing counts is safe, it only delays a block).

use std::collections::HashMap;
use std::net::{IpAddr, Ipv6Addr};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Addresses tracked at once.
const MAX_ADDRESSES: usize = 100_000;

#[derive(Debug)]
pub struct AuthFailures {
    limit: u32,
    window: Duration,
    windows: Mutex<HashMap<IpAddr, Window>>,
}

#[derive(Debug, Clone, Copy)]
struct Window {
    started: Instant,
    failures: u32,
}

/// The key of an address: itself, or for IPv6 its /64 network.
fn key(address: IpAddr) -> IpAddr {
    match address {
        IpAddr::V4(_) => address,
        IpAddr::V6(v6) => match v6.to_ipv4_mapped() {
            Some(v4) => IpAddr::V4(v4),
            None => IpAddr::V6(Ipv6Addr::from_bits(v6.to_bits() & !u128::from(u64::MAX))),
        },
    }
}

impl AuthFailures {
    pub fn new(limit: u32, window: Duration) -> Self {
        Self {
            limit,
            window,
            windows: Mutex::new(HashMap::new()),
        }
    }

    /// How long `address` must wait before it may try again, if it is over the limit.
    pub fn blocked(&self, address: IpAddr) -> Option<Duration> {
        self.blocked_at(address, Instant::now())
    }

    /// Counts a failed authentication of `address`.
    pub fn record(&self, address: IpAddr) {
        self.record_at(address, Instant::now());
    }

    fn blocked_at(&self, address: IpAddr, now: Instant) -> Option<Duration> {
        let windows = self.windows.lock().unwrap_or_else(|p| p.into_inner());
        let window = windows.get(&key(address))?;
        let ends = window.started + self.window;
        (window.failures >= self.limit && now < ends).then(|| ends - now)
    }

    fn record_at(&self, address: IpAddr, now: Instant) {
        let mut windows = self.windows.lock().unwrap_or_else(|p| p.into_inner());
        if windows.len() >= MAX_ADDRESSES {
            windows.retain(|_, w| now < w.started + self.window);
            if windows.len() >= MAX_ADDRESSES {
                windows.clear();
            }
        }
        let window = windows.entry(key(address)).or_insert(Window {
            started: now,
            failures: 0,
        });
        if now >= window.started + self.window {
            *window = Window {
                started: now,
                failures: 0,
            };
        }
        window.failures = window.failures.saturating_add(1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_address_over_the_limit_waits_for_the_end_of_its_window() {
        let failures = AuthFailures::new(3, Duration::from_secs(60));
        let t0 = Instant::now();
        let a: IpAddr = "192.0.2.1".parse().unwrap();
        let b: IpAddr = "192.0.2.2".parse().unwrap();
        for i in 0..3 {
            assert_eq!(failures.blocked_at(a, t0), None, "after {i} failures");
            failures.record_at(a, t0 + Duration::from_secs(i));
        }
        let wait = failures
            .blocked_at(a, t0 + Duration::from_secs(10))
            .unwrap();
        assert_eq!(wait, Duration::from_secs(50));
        assert_eq!(failures.blocked_at(b, t0), None);
        // A new window starts after the old one ended.
        assert_eq!(failures.blocked_at(a, t0 + Duration::from_secs(60)), None);
        failures.record_at(a, t0 + Duration::from_secs(61));
        assert_eq!(failures.blocked_at(a, t0 + Duration::from_secs(62)), None);
    }

    #[test]
    fn ipv6_addresses_count_by_their_network() {
        let failures = AuthFailures::new(2, Duration::from_secs(60));
        let t0 = Instant::now();
        failures.record_at("2001:db8::1".parse().unwrap(), t0);
        failures.record_at("2001:db8::2".parse().unwrap(), t0);
        assert!(
            failures
                .blocked_at("2001:db8::ffff".parse().unwrap(), t0)
                .is_some()
        );
        assert!(
            failures
                .blocked_at("2001:db8:0:1::1".parse().unwrap(), t0)
                .is_none()
        );
    }
}
