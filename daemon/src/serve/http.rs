//! The metrics endpoint's HTTP server: HTTP/1.1 over `std::net`, requests parsed by `httparse`
//! (hyper's parser), one short-lived thread per connection, never the control thread's CPU
//! (threads inherit the supervisor's affinity, which excludes it) and no async runtime.
//!
//! Only `GET /metrics` (any query string) is served (200); any other method or path gets 404,
//! a request that does not parse 400, one whose head exceeds 16 KiB 431. Every response closes
//! its connection. A slow or hostile client stalls nothing but its own connection: the head
//! must arrive within [`HEAD_TIMEOUT`] (in total, however slowly it trickles), the response is
//! written with a write timeout, at most [`MAX_CONNECTIONS`] are served at once (more get 503
//! without a thread), and a failing `accept` (out of descriptors: a flood of connections) is
//! retried after a pause instead of ending the server.
use anyhow::{Context, Result, anyhow};
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::os::fd::AsRawFd;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Longest wait for a request's head (request line and headers), from the connection's accept.
pub const HEAD_TIMEOUT: Duration = Duration::from_secs(5);
/// Longest a response write may block.
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(5);
/// Connections served at once.
pub const MAX_CONNECTIONS: usize = 8;
/// Largest request head.
pub const MAX_HEAD: usize = 16 << 10;

/// Produces the body of `GET /metrics` for a scraper's `Accept` header: (content type, body).
pub type Render = dyn Fn(Option<&str>) -> (&'static str, String) + Send + Sync;

/// Parses a metrics address: `HOST:PORT` (`127.0.0.1:9464`, `[::1]:9464`, `0.0.0.0:9464`,
/// `localhost:9464`) or a bare port (`9464`, meaning `127.0.0.1:9464`: loopback unless the
/// operator names another address). `origin` (the flag or key) names it in errors.
pub fn parse_addr(text: &str, origin: &str) -> Result<SocketAddr> {
    let t = text.trim();
    if let Ok(port) = t.parse::<u16>() {
        return Ok(SocketAddr::from(([127, 0, 0, 1], port)));
    }
    if let Ok(a) = t.parse::<SocketAddr>() {
        return Ok(a);
    }
    match t.to_socket_addrs() {
        Ok(mut it) => it.next().ok_or_else(|| anyhow!("{origin} {t}: the name resolves to no address")),
        Err(_) => Err(anyhow!("{origin} {t}: expected ADDRESS:PORT (e.g. 127.0.0.1:9464) or a port number")),
    }
}

/// A bound, not yet serving, metrics listener.
#[derive(Debug)]
pub struct MetricsServer {
    listener: TcpListener,
    addr: SocketAddr,
}

/// A running server; [`ServerHandle::stop`] ends it.
#[derive(Debug)]
pub struct ServerHandle {
    stop: Arc<AtomicBool>,
    join: Option<JoinHandle<()>>,
    /// Connections being served now (each has a thread).
    active: Arc<AtomicUsize>,
    /// The address it listens on.
    pub addr: SocketAddr,
}

impl MetricsServer {
    /// Binds `addr`; an address that cannot be bound is an error naming `origin` and it.
    pub fn bind(addr: SocketAddr, origin: &str) -> Result<MetricsServer> {
        let listener = TcpListener::bind(addr).with_context(|| format!("{origin} {addr}: cannot listen there"))?;
        let addr = listener.local_addr().unwrap_or(addr);
        Ok(MetricsServer { listener, addr })
    }

    /// The address bound (with the port the OS chose for port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Serves `render` on a thread of its own until stopped.
    pub fn spawn(self, render: Arc<Render>) -> Result<ServerHandle> {
        let stop = Arc::new(AtomicBool::new(false));
        let active = Arc::new(AtomicUsize::new(0));
        let (st, ac) = (stop.clone(), active.clone());
        let addr = self.addr;
        let join = std::thread::Builder::new()
            .name("rmcd-metrics".into())
            .spawn(move || accept_loop(self.listener, render, st, ac))
            .context("spawning the metrics thread")?;
        Ok(ServerHandle { stop, join: Some(join), active, addr })
    }
}

impl ServerHandle {
    /// Connections being served at this moment (at most [`MAX_CONNECTIONS`]); a connection
    /// counts until its thread has closed it, a little after its client read the response.
    pub fn connections(&self) -> usize {
        self.active.load(Ordering::Acquire)
    }

    /// Stops accepting and waits for the accepting thread (connections in flight finish on
    /// their own, bounded by the timeouts).
    pub fn stop(mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(j) = self.join.take() {
            let _ = j.join();
        }
    }
}

impl Drop for ServerHandle {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

/// Waits up to `ms` for the listener to be readable (a connection to accept).
fn readable(l: &TcpListener, ms: i32) -> bool {
    let mut pfd = libc::pollfd { fd: l.as_raw_fd(), events: libc::POLLIN, revents: 0 };
    // SAFETY: one valid pollfd on a descriptor the listener owns.
    unsafe { libc::poll(&mut pfd, 1, ms) > 0 }
}

fn accept_loop(listener: TcpListener, render: Arc<Render>, stop: Arc<AtomicBool>, active: Arc<AtomicUsize>) {
    while !stop.load(Ordering::Relaxed) {
        if !readable(&listener, 200) {
            continue;
        }
        let stream = match listener.accept() {
            Ok((s, _)) => s,
            Err(_) => {
                // EMFILE/ENFILE (a flood of connections), ENOBUFS, ECONNABORTED…: pause, go on.
                std::thread::sleep(Duration::from_millis(50));
                continue;
            }
        };
        if active.load(Ordering::Acquire) >= MAX_CONNECTIONS {
            busy(stream);
            continue;
        }
        active.fetch_add(1, Ordering::AcqRel);
        let (r, a) = (render.clone(), active.clone());
        let spawned = std::thread::Builder::new().name("rmcd-http".into()).spawn(move || {
            serve_connection(stream, &*r);
            a.fetch_sub(1, Ordering::AcqRel);
        });
        if spawned.is_err() {
            active.fetch_sub(1, Ordering::AcqRel);
        }
    }
}

/// 503 without blocking (the socket buffer takes it or the client gets a reset).
fn busy(mut s: TcpStream) {
    let _ = s.set_nonblocking(true);
    let _ = s.write_all(&response(
        503,
        "Service Unavailable",
        "text/plain; charset=utf-8",
        "busy: too many scrapes at once\n",
    ));
}

fn response(code: u16, reason: &str, content_type: &str, body: &str) -> Vec<u8> {
    let mut r = format!(
        "HTTP/1.1 {code} {reason}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    )
    .into_bytes();
    r.extend_from_slice(body.as_bytes());
    r
}

/// What a request head asks for.
#[derive(Debug, PartialEq, Eq)]
enum Route {
    /// `GET /metrics` with this `Accept` header.
    Metrics(Option<String>),
    /// Any other method or path.
    NotFound,
    /// Not HTTP.
    Bad,
}

/// Parses a complete request head.
fn route(head: &[u8]) -> Route {
    let mut headers = [httparse::EMPTY_HEADER; 64];
    let mut req = httparse::Request::new(&mut headers);
    match req.parse(head) {
        Ok(httparse::Status::Complete(_)) => {}
        _ => return Route::Bad,
    }
    let path = req.path.unwrap_or("");
    let path = path.split('?').next().unwrap_or("");
    if req.method != Some("GET") || path != "/metrics" {
        return Route::NotFound;
    }
    let accept = req
        .headers
        .iter()
        .find(|h| h.name.eq_ignore_ascii_case("accept"))
        .map(|h| String::from_utf8_lossy(h.value).into_owned());
    Route::Metrics(accept)
}

/// Reads one request head (up to `\r\n\r\n`) within [`HEAD_TIMEOUT`], answers it, closes.
fn serve_connection(mut s: TcpStream, render: &Render) {
    let start = Instant::now();
    let _ = s.set_write_timeout(Some(WRITE_TIMEOUT));
    let mut head = Vec::with_capacity(1024);
    let mut buf = [0u8; 2048];
    let complete = loop {
        if head.windows(4).any(|w| w == b"\r\n\r\n") {
            break true;
        }
        if head.len() > MAX_HEAD {
            let _ = s.write_all(&response(
                431,
                "Request Header Fields Too Large",
                "text/plain; charset=utf-8",
                "request head too large\n",
            ));
            return;
        }
        let left = HEAD_TIMEOUT.saturating_sub(start.elapsed());
        if left.is_zero() || s.set_read_timeout(Some(left)).is_err() {
            break false;
        }
        match s.read(&mut buf) {
            Ok(0) | Err(_) => break false,
            Ok(n) => head.extend_from_slice(&buf[..n]),
        }
    };
    if !complete {
        return; // silent, slow or gone: only this connection waited
    }
    let bytes = match route(&head) {
        Route::Metrics(accept) => {
            let (ct, body) = render(accept.as_deref());
            response(200, "OK", ct, &body)
        }
        Route::NotFound => {
            response(404, "Not Found", "text/plain; charset=utf-8", "not found: rmcd serves GET /metrics only\n")
        }
        Route::Bad => response(400, "Bad Request", "text/plain; charset=utf-8", "expected an HTTP/1.x request\n"),
    };
    let _ = s.write_all(&bytes);
    let _ = s.flush();
    let _ = s.shutdown(std::net::Shutdown::Write);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_get_metrics_is_served() {
        assert_eq!(route(b"GET /metrics HTTP/1.1\r\nHost: x\r\n\r\n"), Route::Metrics(None));
        assert_eq!(
            route(b"GET /metrics?x=1 HTTP/1.0\r\nAccept: application/openmetrics-text\r\n\r\n"),
            Route::Metrics(Some("application/openmetrics-text".into()))
        );
        assert_eq!(route(b"GET / HTTP/1.1\r\n\r\n"), Route::NotFound);
        assert_eq!(route(b"GET /metrics/x HTTP/1.1\r\n\r\n"), Route::NotFound);
        assert_eq!(route(b"POST /metrics HTTP/1.1\r\n\r\n"), Route::NotFound);
        assert_eq!(route(b"HEAD /metrics HTTP/1.1\r\n\r\n"), Route::NotFound);
        assert_eq!(route(b"\x16\x03\x01\x02\x00\r\n\r\n"), Route::Bad, "a TLS hello");
    }

    #[test]
    fn addresses_default_to_loopback_and_errors_name_the_origin() {
        assert_eq!(parse_addr("9464", "--metrics").unwrap(), "127.0.0.1:9464".parse().unwrap());
        assert_eq!(parse_addr("[::1]:9464", "--metrics").unwrap(), "[::1]:9464".parse().unwrap());
        assert_eq!(parse_addr("0.0.0.0:1", "--metrics").unwrap(), "0.0.0.0:1".parse().unwrap());
        assert!(parse_addr("localhost:9464", "--metrics").unwrap().ip().is_loopback());
        let e = parse_addr("nonsense:port:", "service.metrics =").unwrap_err().to_string();
        assert!(e.starts_with("service.metrics = nonsense:port:: expected ADDRESS:PORT"), "{e}");
        assert!(parse_addr("70000", "--metrics").is_err());
    }

    fn get(addr: SocketAddr, req: &[u8]) -> String {
        let mut s = TcpStream::connect(addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        s.write_all(req).unwrap();
        let mut out = String::new();
        let _ = s.read_to_string(&mut out);
        out
    }

    /// Waits (up to a minute: a loaded CI machine) until the server's connection count passes `ok`.
    fn wait_for(h: &ServerHandle, ok: impl Fn(usize) -> bool, what: &str) {
        let t = Instant::now();
        while !ok(h.connections()) {
            assert!(t.elapsed() < Duration::from_secs(60), "{what}: {} connections", h.connections());
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    #[test]
    fn a_silent_client_does_not_block_a_scrape_and_floods_get_503() {
        let server = MetricsServer::bind("127.0.0.1:0".parse().unwrap(), "--metrics").unwrap();
        let addr = server.local_addr();
        let h = server.spawn(Arc::new(|_: Option<&str>| ("text/plain", "ok 1\n".to_string()))).unwrap();
        let silent = TcpStream::connect(addr).unwrap();
        let t = Instant::now();
        let r = get(addr, b"GET /metrics HTTP/1.1\r\nHost: t\r\n\r\n");
        assert!(r.starts_with("HTTP/1.1 200 OK\r\n") && r.ends_with("\r\n\r\nok 1\n"), "{r}");
        assert!(t.elapsed() < HEAD_TIMEOUT, "the second client did not wait for the first");
        assert!(get(addr, b"GET /x HTTP/1.1\r\n\r\n").starts_with("HTTP/1.1 404 "));
        // The two answered connections count until their threads end (a little after their
        // clients read the response; a loaded machine can take a while): wait for the silent one alone.
        wait_for(&h, |n| n == 1, "only the silent client is served");
        // More silent clients than the server serves at once: the excess gets 503 at once.
        let hold: Vec<TcpStream> = (0..MAX_CONNECTIONS + 2).map(|_| TcpStream::connect(addr).unwrap()).collect();
        wait_for(&h, |n| n == MAX_CONNECTIONS, "the server is full");
        let r = get(addr, b"GET /metrics HTTP/1.1\r\n\r\n");
        assert!(r.starts_with("HTTP/1.1 503 "), "{r}");
        drop(hold);
        drop(silent);
        // The silent ones time out; the server serves again.
        let t = Instant::now();
        loop {
            let r = get(addr, b"GET /metrics HTTP/1.1\r\n\r\n");
            if r.starts_with("HTTP/1.1 200 ") {
                break;
            }
            assert!(t.elapsed() < HEAD_TIMEOUT * 3, "the server did not recover: {r}");
            std::thread::sleep(Duration::from_millis(100));
        }
        h.stop();
        assert!(TcpStream::connect(addr).is_err(), "stopped: nothing listens");
    }
}
