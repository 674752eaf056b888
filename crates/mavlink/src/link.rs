//! One MAVLink 2 endpoint over UDP: a socket, a sequence counter, and the
//! peer to answer.
//!
//! The socket is our own `std::net::UdpSocket` rather than the `mavlink`
//! crate's connection type: the bridge needs read deadlines (a lost link is
//! detected by silence), ephemeral ports for tests that run in parallel, and
//! to know which address spoke last. The `mavlink` crate serializes and parses
//! the messages.

use crate::MavlinkError;
use mavlink::dialects::common::MavMessage;
use mavlink::{MavHeader, MavlinkReader};
use std::collections::VecDeque;
use std::io::ErrorKind;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::time::{Duration, Instant};

/// The largest UDP datagram we read (a MAVLink 2 frame is at most 280 bytes;
/// several may share a datagram).
const DATAGRAM_BYTES: usize = 65_536;

/// Reads `udp:HOST:PORT` (or `HOST:PORT`) into a socket address.
pub fn parse_udp_address(address: &str) -> Result<SocketAddr, MavlinkError> {
    let bad = |reason: &str| MavlinkError::Address {
        address: address.to_string(),
        reason: reason.to_string(),
    };
    let rest = address
        .strip_prefix("udp:")
        .or_else(|| address.strip_prefix("udpin:"))
        .or_else(|| address.strip_prefix("udpout:"))
        .unwrap_or(address);
    if rest.is_empty() {
        return Err(bad("no host and port"));
    }
    let mut addrs = rest.to_socket_addrs().map_err(|e| bad(&format!("{e}")))?;
    addrs
        .next()
        .ok_or_else(|| bad("the host resolves to no address"))
}

/// A received message with who sent it.
#[derive(Debug, Clone)]
pub struct Received {
    /// The sender's system and component.
    pub header: MavHeader,
    /// The message.
    pub msg: MavMessage,
}

/// A MAVLink 2 endpoint on one UDP socket.
pub struct Link {
    socket: UdpSocket,
    peer: Option<SocketAddr>,
    follow_sender: bool,
    header: MavHeader,
    queue: VecDeque<Received>,
    buf: Vec<u8>,
    local: SocketAddr,
}

impl Link {
    /// Binds `local` and answers whoever sent the last datagram (the
    /// autopilot's side: it waits to be spoken to, like PX4's `udpin`).
    pub fn listen(
        local: SocketAddr,
        system_id: u8,
        component_id: u8,
    ) -> Result<Self, MavlinkError> {
        let socket = UdpSocket::bind(local).map_err(|source| MavlinkError::Socket {
            address: local.to_string(),
            source,
        })?;
        Self::new(socket, None, true, system_id, component_id)
    }

    /// Binds an ephemeral port and talks to `remote` (the companion's side).
    pub fn connect(
        remote: SocketAddr,
        system_id: u8,
        component_id: u8,
    ) -> Result<Self, MavlinkError> {
        let local: SocketAddr = if remote.ip().is_loopback() {
            SocketAddr::from(([127, 0, 0, 1], 0))
        } else if remote.is_ipv6() {
            SocketAddr::from(([0u16; 8], 0))
        } else {
            SocketAddr::from(([0, 0, 0, 0], 0))
        };
        let socket = UdpSocket::bind(local).map_err(|source| MavlinkError::Socket {
            address: local.to_string(),
            source,
        })?;
        Self::new(socket, Some(remote), false, system_id, component_id)
    }

    fn new(
        socket: UdpSocket,
        peer: Option<SocketAddr>,
        follow_sender: bool,
        system_id: u8,
        component_id: u8,
    ) -> Result<Self, MavlinkError> {
        let local = socket.local_addr().map_err(|source| MavlinkError::Socket {
            address: "(unbound)".into(),
            source,
        })?;
        Ok(Self {
            socket,
            peer,
            follow_sender,
            header: MavHeader {
                system_id: u32::from(system_id),
                component_id,
                sequence: 0,
            },
            queue: VecDeque::new(),
            buf: vec![0; DATAGRAM_BYTES],
            local,
        })
    }

    /// The address this endpoint is bound to (the port tests connect to).
    pub fn local_addr(&self) -> SocketAddr {
        self.local
    }

    /// Who we talk to (`None` until a listener has been spoken to).
    pub fn peer(&self) -> Option<SocketAddr> {
        self.peer
    }

    /// Sends one MAVLink 2 message to the peer; `Ok(false)` when there is no
    /// peer yet (a listener nobody has spoken to).
    pub fn send(&mut self, msg: &MavMessage) -> Result<bool, MavlinkError> {
        let Some(peer) = self.peer else {
            return Ok(false);
        };
        let mut bytes = Vec::with_capacity(280);
        mavlink::write_v2_msg(&mut bytes, self.header, msg).map_err(|e| MavlinkError::Socket {
            address: peer.to_string(),
            source: std::io::Error::other(format!("could not serialize {msg:?}: {e}")),
        })?;
        self.header.sequence = self.header.sequence.wrapping_add(1);
        match self.socket.send_to(&bytes, peer) {
            Ok(_) => Ok(true),
            // The peer's port is closed (ICMP unreachable): the message is
            // lost as on any UDP link; silence will tell the caller.
            Err(e) if e.kind() == ErrorKind::ConnectionRefused => Ok(true),
            Err(source) => Err(MavlinkError::Socket {
                address: peer.to_string(),
                source,
            }),
        }
    }

    /// The next message, waiting until `deadline` at most; `None` when
    /// nothing came.
    pub fn recv_until(&mut self, deadline: Instant) -> Result<Option<Received>, MavlinkError> {
        loop {
            if let Some(r) = self.queue.pop_front() {
                return Ok(Some(r));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            let wait = (deadline - now).max(Duration::from_micros(100));
            self.socket
                .set_read_timeout(Some(wait))
                .map_err(|source| self.socket_error(source))?;
            match self.socket.recv_from(&mut self.buf) {
                Ok((n, from)) => {
                    if self.follow_sender {
                        self.peer = Some(from);
                    }
                    self.parse_datagram(n);
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::WouldBlock
                            | ErrorKind::TimedOut
                            | ErrorKind::ConnectionRefused
                            | ErrorKind::Interrupted
                    ) => {}
                Err(source) => return Err(self.socket_error(source)),
            }
        }
    }

    fn parse_datagram(&mut self, n: usize) {
        let Some(bytes) = self.buf.get(..n) else {
            return;
        };
        let mut reader = MavlinkReader::new(bytes);
        // A datagram holds whole frames; the reader skips bytes that are not
        // a CRC-valid frame and stops at the end of the datagram.
        while let Ok((header, msg)) = reader.read_any_message::<MavMessage>() {
            self.queue.push_back(Received { header, msg });
        }
    }

    fn socket_error(&self, source: std::io::Error) -> MavlinkError {
        MavlinkError::Socket {
            address: self.local.to_string(),
            source,
        }
    }
}
