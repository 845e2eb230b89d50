//! UDP (SPEC: a datagram carries one or more whole stream-framed frames; a frame never continues in
//! the next datagram), so the same stream decoder reads it.
//!
//! [`UdpLink`] is both a [`Source`] and a [`Sink`]: a host binds a local address and receives; a
//! device (the simulator) connects to the host's address, sends one datagram per [`Sink::send`] call,
//! and reads commands from the same socket. A bound link without a connected peer answers whoever
//! sent the last datagram.
use std::io;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::time::Duration;

use crate::{Chunk, Clock, Error, Poll, Sink, Source};

/// Largest datagram accepted.
const MAX_DATAGRAM: usize = 65_536;

/// A UDP socket carrying protocol frames.
#[derive(Debug)]
pub struct UdpLink {
    socket: UdpSocket,
    peer: Option<SocketAddr>,
    connected: bool,
    buf: Vec<u8>,
}

fn resolve(addr: &str) -> Result<SocketAddr, Error> {
    addr.to_socket_addrs()
        .map_err(|e| Error::InvalidArgument(format!("bad UDP address {addr:?}: {e}")))?
        .next()
        .ok_or_else(|| Error::InvalidArgument(format!("UDP address {addr:?} resolves to nothing")))
}

impl UdpLink {
    /// Binds `addr` (e.g. `127.0.0.1:9000`, `0.0.0.0:9000`) to receive datagrams.
    pub fn bind(addr: &str) -> Result<Self, Error> {
        let a = resolve(addr)?;
        let socket =
            UdpSocket::bind(a).map_err(|e| Error::io(format!("cannot bind UDP {a}"), e))?;
        Ok(UdpLink {
            socket,
            peer: None,
            connected: false,
            buf: vec![0; MAX_DATAGRAM],
        })
    }

    /// A socket on an ephemeral port that sends to `addr` (and receives only from it).
    pub fn connect(addr: &str) -> Result<Self, Error> {
        let a = resolve(addr)?;
        let local: SocketAddr = if a.is_ipv4() {
            ([0, 0, 0, 0], 0).into()
        } else {
            ([0u16; 8], 0).into()
        };
        let socket =
            UdpSocket::bind(local).map_err(|e| Error::io("cannot open a UDP socket", e))?;
        socket
            .connect(a)
            .map_err(|e| Error::io(format!("cannot connect UDP to {a}"), e))?;
        Ok(UdpLink {
            socket,
            peer: Some(a),
            connected: true,
            buf: vec![0; MAX_DATAGRAM],
        })
    }

    /// The local address (useful after binding port 0).
    pub fn local_addr(&self) -> Result<SocketAddr, Error> {
        self.socket
            .local_addr()
            .map_err(|e| Error::io("cannot read the UDP address", e))
    }

    /// Receives one datagram within `timeout` without a clock (`None` on timeout).
    pub fn recv_raw(&mut self, timeout: Duration) -> Result<Option<&[u8]>, Error> {
        if timeout.is_zero() {
            self.socket.set_nonblocking(true)
        } else {
            self.socket
                .set_nonblocking(false)
                .and_then(|_| self.socket.set_read_timeout(Some(timeout)))
        }
        .map_err(|e| Error::io("cannot configure the UDP socket", e))?;
        let r = if self.connected {
            self.socket.recv(&mut self.buf).map(|n| (n, None))
        } else {
            self.socket
                .recv_from(&mut self.buf)
                .map(|(n, a)| (n, Some(a)))
        };
        match r {
            Ok((n, from)) => {
                if from.is_some() {
                    self.peer = from;
                }
                Ok(self.buf.get(..n))
            }
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock
                        | io::ErrorKind::TimedOut
                        | io::ErrorKind::Interrupted
                ) =>
            {
                Ok(None)
            }
            // A connected socket gets ECONNREFUSED when the host's port is closed: nobody listening yet.
            Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => Ok(None),
            Err(e) => Err(Error::io("cannot receive UDP", e)),
        }
    }
}

impl Source for UdpLink {
    fn poll(&mut self, clock: &dyn Clock, timeout: Duration) -> Result<Poll, Error> {
        Ok(match self.recv_raw(timeout)? {
            Some(b) => {
                let bytes = b.to_vec();
                Poll::Data(Chunk {
                    t_us: clock.now_us(),
                    bytes,
                })
            }
            None => Poll::Idle,
        })
    }
}

impl Sink for UdpLink {
    fn send(&mut self, bytes: &[u8], _now_us: u64) -> Result<(), Error> {
        let r = if self.connected {
            self.socket.send(bytes)
        } else if let Some(p) = self.peer {
            self.socket.send_to(bytes, p)
        } else {
            // Nobody to answer yet.
            return Ok(());
        };
        match r {
            Ok(_) => Ok(()),
            // The host is not listening (yet): datagrams are lost, as on a real network.
            Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => Ok(()),
            Err(e) => Err(Error::io("cannot send UDP", e)),
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may unwrap (workspace rule)
mod tests {
    use super::*;
    use crate::ManualClock;

    #[test]
    fn loopback_datagrams_keep_their_boundaries_and_replies_go_back() {
        let mut host = UdpLink::bind("127.0.0.1:0").unwrap();
        let addr = host.local_addr().unwrap().to_string();
        let mut dev = UdpLink::connect(&addr).unwrap();
        let clock = ManualClock { now_us: 77 };
        for i in 1..=20u8 {
            dev.send(&[i, i, 0], 0).unwrap();
        }
        let mut got = Vec::new();
        while got.len() < 20 {
            match host.poll(&clock, Duration::from_millis(500)).unwrap() {
                Poll::Data(c) => {
                    assert_eq!(c.t_us, 77);
                    got.push(c.bytes)
                }
                _ => panic!("datagram lost on loopback"),
            }
        }
        for (i, d) in got.iter().enumerate() {
            let b = i as u8 + 1;
            assert_eq!(d, &vec![b, b, 0]);
        }
        host.send(&[5, 0], 0).unwrap();
        assert_eq!(
            dev.recv_raw(Duration::from_millis(500)).unwrap(),
            Some(&[5u8, 0][..])
        );
        assert_eq!(host.poll(&clock, Duration::ZERO).unwrap(), Poll::Idle);
    }

    #[test]
    fn bad_address_is_a_clear_error() {
        assert!(UdpLink::bind("not an address")
            .unwrap_err()
            .to_string()
            .contains("bad UDP address"));
    }
}
