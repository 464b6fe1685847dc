//! The relay on loopback against an echo server: the delay is added each way, a cut holds the
//! bytes and a heal lets them through in order, a bad command is refused by name.
//! (Lower bounds on time only, and generous upper ones: this machine is shared.)

use link::control::Command;
use link::lane::LinkSettings;
use link::relay::Link;
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::time::{Duration, Instant};

fn echo_server() -> String {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = l.local_addr().unwrap().to_string();
    std::thread::spawn(move || {
        for s in l.incoming() {
            let mut s = s.unwrap();
            std::thread::spawn(move || {
                let mut buf = [0u8; 1024];
                while let Ok(n) = s.read(&mut buf) {
                    if n == 0 || s.write_all(&buf[..n]).is_err() {
                        break;
                    }
                }
            });
        }
    });
    addr
}

fn relay(settings: LinkSettings) -> (String, String, std::sync::Arc<Link>) {
    let upstream = echo_server();
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let c = TcpListener::bind("127.0.0.1:0").unwrap();
    let (addr, control) = (l.local_addr().unwrap().to_string(), c.local_addr().unwrap().to_string());
    let link = Link::new(settings, 7, None);
    let (a, b) = (link.clone(), link.clone());
    std::thread::spawn(move || link::relay::serve(l, upstream, a));
    std::thread::spawn(move || link::serve_control(c, b));
    (addr, control, link)
}

fn round_trip(s: &mut TcpStream, byte: u8) -> Duration {
    let t = Instant::now();
    s.write_all(&[byte]).unwrap();
    let mut b = [0u8; 1];
    s.read_exact(&mut b).unwrap();
    assert_eq!(b[0], byte);
    t.elapsed()
}

#[test]
fn delay_is_added_each_way() {
    let (addr, control, _) = relay(LinkSettings { delay_ms: 40.0, ..Default::default() });
    let mut s = TcpStream::connect(&addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let rtts: Vec<Duration> = (0..5).map(|i| round_trip(&mut s, i)).collect();
    assert!(rtts.iter().all(|r| *r >= Duration::from_millis(80)), "{rtts:?}");
    assert!(rtts.iter().all(|r| *r < Duration::from_millis(1000)), "{rtts:?}");
    // changed while it runs, through the control port
    let answer = link::send(&control, "set delay_ms=0").unwrap();
    assert!(answer.starts_with("ok ") && answer.contains("\"delay_ms\":0.0"), "{answer}");
    let fast = round_trip(&mut s, 9);
    assert!(fast < Duration::from_millis(80), "{fast:?}");
}

#[test]
fn a_cut_holds_the_bytes_and_a_heal_lets_them_through_in_order() {
    let (addr, _, link) = relay(LinkSettings::default());
    let mut s = TcpStream::connect(&addr).unwrap();
    s.set_read_timeout(Some(Duration::from_millis(300))).unwrap();
    round_trip(&mut s, 1);
    link.command(&Command::Cut, "cut", "test").unwrap();
    s.write_all(&[10, 11, 12]).unwrap();
    let mut b = [0u8; 3];
    assert!(s.read(&mut b).is_err(), "nothing crosses a cut link");
    link.command(&Command::Heal, "heal", "test").unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    s.read_exact(&mut b).unwrap();
    assert_eq!(b, [10, 11, 12]);
    let r = link.report();
    assert!(r.to_upstream.max_hold_s >= 0.3, "held for the cut: {}", r.to_upstream.max_hold_s);
    assert_eq!(r.events.len(), 2);
    assert_eq!(r.connections, 1);
}

#[test]
fn bad_commands_are_refused_by_name() {
    let (_, control, link) = relay(LinkSettings::default());
    let e = link::send(&control, "set loss=3").unwrap_err().to_string();
    assert!(e.contains("loss") && e.contains("[0, 1]"), "{e}");
    let e = link::send(&control, "partition").unwrap_err().to_string();
    assert!(e.contains("'partition'"), "{e}");
    assert_eq!(link.settings(), LinkSettings::default(), "nothing changed");
}

/// The UDP relay on loopback, `delay_ms` each way, in front of an echo server: a client
/// connected to it (reads time out after `timeout`), and the link.
fn udp_relay(delay_ms: f64, timeout: Duration) -> (std::net::UdpSocket, std::sync::Arc<Link>) {
    use std::net::UdpSocket;
    let echo = UdpSocket::bind("127.0.0.1:0").unwrap();
    let upstream = echo.local_addr().unwrap().to_string();
    std::thread::spawn(move || {
        let mut b = [0u8; 64];
        while let Ok((n, a)) = echo.recv_from(&mut b) {
            let _ = echo.send_to(&b[..n], a);
        }
    });
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = sock.local_addr().unwrap();
    let link = Link::new(LinkSettings { delay_ms, ..Default::default() }, 3, None);
    let l = link.clone();
    std::thread::spawn(move || link::udp::serve(sock, upstream, l));
    let c = UdpSocket::bind("127.0.0.1:0").unwrap();
    c.connect(addr).unwrap();
    c.set_read_timeout(Some(timeout)).unwrap();
    (c, link)
}

/// A freeze drops nothing: what was sent meanwhile arrives at the thaw, all of it, in order.
#[test]
fn udp_datagrams_held_by_a_freeze_leave_in_order_at_the_thaw() {
    let (c, link) = udp_relay(5.0, Duration::from_millis(200));
    let mut b = [0u8; 8];
    c.send(&[0]).unwrap();
    assert_eq!(c.recv(&mut b).unwrap(), 1, "the control: it crosses before the freeze");
    link.command(&Command::Freeze, "freeze", "test").unwrap();
    for k in 1..=20u8 {
        c.send(&[k]).unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(c.recv(&mut b).is_err(), "nothing crosses a frozen link");
    let thawed = Instant::now();
    link.command(&Command::Thaw, "thaw", "test").unwrap();
    let got: Vec<u8> = (0..20).map(|_| c.recv(&mut b).map(|_| b[0]).unwrap_or(0)).collect();
    assert_eq!(got, (1..=20).collect::<Vec<u8>>(), "all of it, in order");
    assert!(thawed.elapsed() < Duration::from_millis(150), "at once: {:?}", thawed.elapsed());
    let r = link.report();
    assert_eq!((r.to_upstream.cut_dropped, r.to_upstream.lost), (0, 0), "nothing dropped");
    assert_eq!(r.to_upstream.frozen_held, 20, "{:?}", r.to_upstream);
    assert!(r.to_upstream.max_hold_s >= 0.2, "held for the freeze: {}", r.to_upstream.max_hold_s);
}

#[test]
fn udp_datagrams_are_delayed_dropped_by_loss_and_by_a_cut() {
    let (c, link) = udp_relay(30.0, Duration::from_millis(500));
    let mut b = [0u8; 8];
    let t = Instant::now();
    c.send(&[1]).unwrap();
    assert_eq!(c.recv(&mut b).unwrap(), 1);
    assert!(t.elapsed() >= Duration::from_millis(60), "{:?}", t.elapsed());
    link.command(&Command::Cut, "cut", "test").unwrap();
    c.send(&[2]).unwrap();
    assert!(c.recv(&mut b).is_err(), "nothing crosses a cut link");
    link.command(&Command::Heal, "heal", "test").unwrap();
    link.command(&Command::Set(vec![("loss".into(), "1".into())]), "set loss=1", "test").unwrap();
    c.send(&[3]).unwrap();
    assert!(c.recv(&mut b).is_err(), "all lost");
    let r = link.report();
    assert_eq!((r.to_upstream.cut_dropped, r.to_upstream.lost), (1, 1), "{:?}", r.to_upstream);
}
