//! A headless viewer: a client of the Foxglove WebSocket protocol (`foxglove.sdk.v1`) that subscribes to
//! channels and collects their messages, as the Foxglove app does. For the tests and the bench.

use std::collections::BTreeMap;
use std::net::TcpStream;
use std::time::Duration;
use tungstenite::client::IntoClientRequest;
use tungstenite::http::HeaderValue;
use tungstenite::protocol::Message as Frame;
use tungstenite::WebSocket;

/// A channel the server advertised.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Advertised {
    pub id: u64,
    pub topic: String,
    pub encoding: String,
    pub schema_name: String,
}

/// What the server sent.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// New channels (already recorded in [`Viewer::channels`]).
    Advertise(Vec<Advertised>),
    /// A message on a subscribed channel.
    Message {
        topic: String,
        log_time: u64,
        data: Vec<u8>,
    },
    /// The server's time (playback).
    Time(u64),
    /// A playback state: status (0 playing, 1 paused, 2 buffering, 3 ended) and current time.
    Playback { status: u8, time: u64 },
    /// Any other JSON message (serverInfo, status, ...), with its `op`.
    Json { op: String, value: serde_json::Value },
    /// Any other frame.
    Other,
    /// No frame within the read timeout.
    Idle,
    /// The server closed the connection.
    Closed,
}

/// A connected viewer.
pub struct Viewer {
    socket: WebSocket<TcpStream>,
    pub channels: BTreeMap<u64, Advertised>,
    /// Subscription id → channel id.
    subscriptions: BTreeMap<u32, u64>,
    next_subscription: u32,
}

pub type Error = Box<dyn std::error::Error + Send + Sync>;

impl Viewer {
    /// Connects to the server on `127.0.0.1:port`; reads time out after `timeout` ([`Event::Idle`]).
    pub fn connect(port: u16, timeout: Duration) -> Result<Viewer, Error> {
        let stream = TcpStream::connect(("127.0.0.1", port))?;
        stream.set_read_timeout(Some(timeout))?;
        let mut request = format!("ws://127.0.0.1:{port}/").into_client_request()?;
        request
            .headers_mut()
            .insert("Sec-WebSocket-Protocol", HeaderValue::from_static("foxglove.sdk.v1"));
        let (socket, _) = tungstenite::client(request, stream).map_err(|e| e.to_string())?;
        Ok(Viewer {
            socket,
            channels: BTreeMap::new(),
            subscriptions: BTreeMap::new(),
            next_subscription: 1,
        })
    }

    /// Subscribes to every advertised channel not yet subscribed to, in one request.
    pub fn subscribe_all(&mut self) -> Result<usize, Error> {
        let new: Vec<u64> = self
            .channels
            .keys()
            .filter(|id| !self.subscriptions.values().any(|c| c == *id))
            .copied()
            .collect();
        if new.is_empty() {
            return Ok(0);
        }
        let mut subs = Vec::new();
        for channel in &new {
            let id = self.next_subscription;
            self.next_subscription += 1;
            self.subscriptions.insert(id, *channel);
            subs.push(serde_json::json!({ "id": id, "channelId": channel }));
        }
        self.send_text(&serde_json::json!({ "op": "subscribe", "subscriptions": subs }).to_string())?;
        Ok(new.len())
    }

    /// Sends a text frame as it is (a test sends malformed ones too).
    pub fn send_text(&mut self, text: &str) -> Result<(), Error> {
        self.socket.send(Frame::Text(text.into()))?;
        Ok(())
    }

    /// Sends a binary frame as it is.
    pub fn send_binary(&mut self, bytes: &[u8]) -> Result<(), Error> {
        self.socket.send(Frame::Binary(bytes.to_vec().into()))?;
        Ok(())
    }

    /// Asks the server to play (or pause) at `speed`, seeking to `seek` if given.
    pub fn playback(&mut self, play: bool, speed: f32, seek: Option<u64>) -> Result<(), Error> {
        let mut b = vec![3u8, if play { 0 } else { 1 }];
        b.extend_from_slice(&speed.to_le_bytes());
        b.push(seek.is_some() as u8);
        b.extend_from_slice(&seek.unwrap_or(0).to_le_bytes());
        let id = b"viewer";
        b.extend_from_slice(&(id.len() as u32).to_le_bytes());
        b.extend_from_slice(id);
        self.send_binary(&b)
    }

    /// The next event.
    pub fn read(&mut self) -> Result<Event, Error> {
        let frame = match self.socket.read() {
            Ok(f) => f,
            Err(tungstenite::Error::Io(e))
                if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) =>
            {
                return Ok(Event::Idle)
            }
            Err(tungstenite::Error::ConnectionClosed | tungstenite::Error::AlreadyClosed) => return Ok(Event::Closed),
            Err(e) => return Err(e.into()),
        };
        match frame {
            Frame::Text(t) => {
                let value: serde_json::Value = serde_json::from_str(t.as_str())?;
                let op = value["op"].as_str().unwrap_or_default().to_owned();
                if op == "advertise" {
                    let mut new = Vec::new();
                    for c in value["channels"].as_array().into_iter().flatten() {
                        let a = Advertised {
                            id: c["id"].as_u64().ok_or("advertise without an id")?,
                            topic: c["topic"].as_str().unwrap_or_default().to_owned(),
                            encoding: c["encoding"].as_str().unwrap_or_default().to_owned(),
                            schema_name: c["schemaName"].as_str().unwrap_or_default().to_owned(),
                        };
                        self.channels.insert(a.id, a.clone());
                        new.push(a);
                    }
                    return Ok(Event::Advertise(new));
                }
                Ok(Event::Json { op, value })
            }
            Frame::Binary(b) => match b.first() {
                Some(1) if b.len() >= 13 => {
                    let sub = u32::from_le_bytes([b[1], b[2], b[3], b[4]]);
                    let log_time = u64::from_le_bytes(b[5..13].try_into()?);
                    let channel = self.subscriptions.get(&sub).ok_or("a message on no subscription")?;
                    let topic = self.channels.get(channel).map(|c| c.topic.clone()).unwrap_or_default();
                    Ok(Event::Message {
                        topic,
                        log_time,
                        data: b[13..].to_vec(),
                    })
                }
                Some(2) if b.len() >= 9 => Ok(Event::Time(u64::from_le_bytes(b[1..9].try_into()?))),
                Some(5) if b.len() >= 10 => Ok(Event::Playback {
                    status: b[1],
                    time: u64::from_le_bytes(b[2..10].try_into()?),
                }),
                _ => Ok(Event::Other),
            },
            Frame::Close(_) => Ok(Event::Closed),
            _ => Ok(Event::Other),
        }
    }

    /// Reads events until `done` says so, giving up after `idle` events in a row without a frame.
    pub fn read_until(
        &mut self,
        max_idle: usize,
        mut done: impl FnMut(&mut Self, &Event) -> bool,
    ) -> Result<bool, Error> {
        let mut idle = 0;
        loop {
            let e = self.read()?;
            match e {
                Event::Idle => {
                    idle += 1;
                    if idle >= max_idle {
                        return Ok(false);
                    }
                }
                Event::Closed => return Ok(done(self, &e)),
                _ => idle = 0,
            }
            if done(self, &e) {
                return Ok(true);
            }
        }
    }
}
