// The coordinator's ZAP handler with real CURVE sockets on 127.0.0.1: listed keys get in,
// unlisted and denied ones do not, and a key added to the allow-list works without a restart.

#include <cstdio>
#include <fstream>
#include <optional>
#include <set>

#include <zmq_addon.hpp>

#include <gtest/gtest.h>

#include "common/curve_keys.hpp"
#include "coordinator/broker/zap_authenticator.hpp"
#include "tests/farm/farm_harness.hpp"

namespace gripfarm::test {
namespace {

/// A CURVE ROUTER on 127.0.0.1 guarded by a ZapAuthenticator on `allow`.
struct Server {
  explicit Server(const std::string& allow) {
    keys.own = generate_key_pair();
    zap = std::make_unique<ZapAuthenticator>(context, &router, allow, std::vector<std::string>{},
                                             [this](const std::string& line) {
                                               std::lock_guard lock(mutex);
                                               log.push_back(line);
                                             });
    apply_server_security(router, keys);
    router.set(zmq::sockopt::linger, 0);
    router.bind("tcp://127.0.0.1:*");
    endpoint = router.get(zmq::sockopt::last_endpoint);
  }
  /// The next message within `timeout`: its payload and ZAP user id; nullopt if none came.
  std::optional<std::pair<std::string, std::string>> receive(std::chrono::milliseconds timeout) {
    std::vector<zmq::pollitem_t> items{{static_cast<void*>(router), 0, ZMQ_POLLIN, 0}};
    if (zmq::poll(items, timeout) == 0) return std::nullopt;
    zmq::message_t id, payload;
    (void)router.recv(id);
    (void)router.recv(payload);
    const char* user = zmq_msg_gets(payload.handle(), "User-Id");
    return std::pair{payload.to_string(), std::string(user == nullptr ? "" : user)};
  }
  std::string joined_log() {
    std::lock_guard lock(mutex);
    std::string all;
    for (const auto& l : log) all += l + "\n";
    return all;
  }
  CurveServerKeys keys;
  zmq::context_t context{1};
  zmq::socket_t router{context, zmq::socket_type::router};
  std::unique_ptr<ZapAuthenticator> zap;
  std::string endpoint;
  std::mutex mutex;
  std::vector<std::string> log;
};

/// A CURVE DEALER that connects and sends `text`.
struct Client {
  Client(zmq::context_t& context, const Server& server, const CurveKeyPair& own,
         const std::string& text)
      : socket(context, zmq::socket_type::dealer) {
    socket.set(zmq::sockopt::linger, 0);
    apply_client_security(socket, CurveClientKeys{own, server.keys.own.public_key});
    socket.connect(server.endpoint);
    socket.send(zmq::buffer(text), zmq::send_flags::dontwait);
  }
  zmq::socket_t socket;
};

/// Polls `f` until true or the deadline passes.
bool eventually(const std::function<bool()>& f, std::chrono::milliseconds timeout = 10s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (f()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return f();
}

void write_allow(const std::string& path, const std::vector<std::string>& keys) {
  // Written next to it and renamed over it, as editors do: the reload sees a new file.
  const std::string tmp = path + ".new";
  {
    std::ofstream out(tmp);
    out << "# test allow-list\n";
    for (const auto& k : keys) out << k << " some-worker\n";
  }
  std::rename(tmp.c_str(), path.c_str());
}

TEST(ZapAuthenticator, StopsAtOnceInsteadOfWaitingOutItsPoll) {
  // Its thread polls in 100 ms steps. Once it has answered a request it is back in that poll;
  // destroying the handler must wake it, not wait the poll out (the best of three tries, so a
  // slow time slice on a loaded machine does not count).
  auto fastest = std::chrono::steady_clock::duration::max();
  for (int i = 0; i < 3; ++i) {
    zmq::context_t context{1};
    auto zap = std::make_unique<ZapAuthenticator>(context, nullptr, "", std::vector<std::string>{},
                                                  [](const std::string&) {});
    zmq::socket_t request(context, zmq::socket_type::req);
    request.set(zmq::sockopt::linger, 0);
    request.connect("inproc://zeromq.zap.01");
    const std::vector<std::string> frames{"1.0", "1", "gripfarm", "127.0.0.1", "", "NULL"};
    for (std::size_t f = 0; f < frames.size(); ++f)
      request.send(zmq::buffer(frames[f]),
                   f + 1 < frames.size() ? zmq::send_flags::sndmore : zmq::send_flags::none);
    std::vector<zmq::message_t> reply;
    ASSERT_TRUE(zmq::recv_multipart(request, std::back_inserter(reply)));
    ASSERT_GE(reply.size(), 3u);
    EXPECT_EQ(reply[2].to_string(), "200");  // a keyless handler admits NULL
    const auto before = std::chrono::steady_clock::now();
    zap.reset();
    fastest = std::min(fastest, std::chrono::steady_clock::now() - before);
  }
  EXPECT_LT(fastest, 50ms);
}

TEST(ZapAuthenticator, AcceptsListedKeysAndRefusesOthersWithTheirKeyLogged) {
  TempDir dir;
  const CurveKeyPair listed = generate_key_pair(), unlisted = generate_key_pair();
  write_allow(dir.path("allow"), {listed.public_key});
  Server server(dir.path("allow"));
  zmq::context_t clients{1};
  Client bad(clients, server, unlisted, "from unlisted");
  ASSERT_TRUE(eventually([&] { return server.zap->counters().refused >= 1; }))
      << server.joined_log();
  Client good(clients, server, listed, "from listed");
  const auto got = server.receive(10s);
  ASSERT_TRUE(got);
  EXPECT_EQ(got->first, "from listed");
  EXPECT_EQ(got->second, listed.public_key) << "the ZAP user id is the client's Z85 key";
  EXPECT_FALSE(server.receive(50ms)) << "nothing from the unlisted client";
  EXPECT_EQ(server.zap->counters().accepted, 1u);
  const std::string log = server.joined_log();
  EXPECT_NE(log.find("refused a connection from 127.0.0.1 with key " + unlisted.public_key),
            std::string::npos)
      << log;
}

TEST(ZapAuthenticator, AKeyAddedToTheAllowListIsAcceptedWithoutRestart) {
  TempDir dir;
  const CurveKeyPair first = generate_key_pair(), later = generate_key_pair();
  write_allow(dir.path("allow"), {first.public_key});
  Server server(dir.path("allow"));
  zmq::context_t clients{1};
  {
    Client early(clients, server, later, "too early");
    ASSERT_TRUE(eventually([&] { return server.zap->counters().refused >= 1; }));
  }
  write_allow(dir.path("allow"), {first.public_key, later.public_key});
  Client now(clients, server, later, "after the reload");
  const auto got = server.receive(10s);
  ASSERT_TRUE(got) << server.joined_log();
  EXPECT_EQ(got->first, "after the reload");
  EXPECT_EQ(server.zap->counters().reloads, 1u);
  // Removing it again refuses it at the next handshake.
  write_allow(dir.path("allow"), {first.public_key});
  const auto refused_before = server.zap->counters().refused;
  Client removed(clients, server, later, "after removal");
  ASSERT_TRUE(eventually([&] { return server.zap->counters().refused > refused_before; }));
  EXPECT_FALSE(server.receive(50ms));
}

TEST(ZapAuthenticator, ADeniedKeyIsRefusedWhateverTheListSaysAndABrokenReloadKeepsTheOldList) {
  TempDir dir;
  const CurveKeyPair a = generate_key_pair(), b = generate_key_pair();
  write_allow(dir.path("allow"), {a.public_key, b.public_key});
  Server server(dir.path("allow"));
  server.zap->deny(a.public_key);
  zmq::context_t clients{1};
  Client denied(clients, server, a, "denied");
  ASSERT_TRUE(eventually([&] { return server.zap->counters().refused >= 1; }));
  EXPECT_NE(server.joined_log().find("denied for the rest of the run"), std::string::npos);
  {
    std::ofstream broken(dir.path("allow.new"));
    broken << "not a key\n";
  }
  std::rename(dir.path("allow.new").c_str(), dir.path("allow").c_str());
  Client still(clients, server, b, "b still in");
  const auto got = server.receive(10s);
  ASSERT_TRUE(got) << server.joined_log();
  EXPECT_EQ(got->first, "b still in");
  EXPECT_NE(server.joined_log().find("keeping the previous one"), std::string::npos)
      << server.joined_log();
}

TEST(ZapAuthenticator, AClientWithoutKeysIsRefusedBeforeZapAndLogged) {
  TempDir dir;
  write_allow(dir.path("allow"), {generate_key_pair().public_key});
  Server server(dir.path("allow"));
  zmq::context_t clients{1};
  zmq::socket_t plain(clients, zmq::socket_type::dealer);
  plain.set(zmq::sockopt::linger, 0);
  plain.connect(server.endpoint);
  plain.send(zmq::str_buffer("no keys"), zmq::send_flags::dontwait);
  ASSERT_TRUE(eventually([&] { return server.zap->counters().failed_handshakes >= 1; }));
  EXPECT_FALSE(server.receive(50ms));
  EXPECT_NE(server.joined_log().find("failed the CURVE handshake"), std::string::npos);
}

TEST(ZapAuthenticator, ABadAllowListIsRefusedAtStart) {
  TempDir dir;
  write_file(dir.path("allow"), "garbage\n");
  zmq::context_t context{1};
  EXPECT_THROW(ZapAuthenticator(context, nullptr, dir.path("allow"), {}, [](const std::string&) {}),
               CurveKeyError);
  EXPECT_THROW(ZapAuthenticator(context, nullptr, dir.path("none"), {}, [](const std::string&) {}),
               CurveKeyError);
}

/// A keyless ROUTER on 127.0.0.1 with a ZAP domain, guarded by a keyless ZapAuthenticator.
struct KeylessServer {
  explicit KeylessServer(ConnectionLimits limits = {0, 0}) {
    zap = std::make_unique<ZapAuthenticator>(context, &router, "", std::vector<std::string>{},
                                             [](const std::string&) {}, limits);
    router.set(zmq::sockopt::zap_domain, "gripfarm");
    router.set(zmq::sockopt::linger, 0);
    router.bind("tcp://127.0.0.1:*");
    endpoint = router.get(zmq::sockopt::last_endpoint);
  }
  struct Got {
    std::string routing_id, payload, connection;
  };
  std::optional<Got> receive(std::chrono::milliseconds timeout) {
    std::vector<zmq::pollitem_t> items{{static_cast<void*>(router), 0, ZMQ_POLLIN, 0}};
    if (zmq::poll(items, timeout) == 0) return std::nullopt;
    zmq::message_t id, payload;
    (void)router.recv(id);
    (void)router.recv(payload);
    const char* connection = zmq_msg_gets(payload.handle(), kConnectionProperty);
    return Got{id.to_string(), payload.to_string(), connection == nullptr ? "" : connection};
  }
  zmq::context_t context{1};
  zmq::socket_t router{context, zmq::socket_type::router};
  std::unique_ptr<ZapAuthenticator> zap;
  std::string endpoint;
};

TEST(ZapAuthenticator, AKeylessConnectionIsNamedByTheHandlerNotByTheRoutingIdThePeerSets) {
  KeylessServer server;
  zmq::context_t clients{1};
  std::vector<std::string> names;
  for (const char* text : {"first", "second"}) {
    zmq::socket_t peer(clients, zmq::socket_type::dealer);
    peer.set(zmq::sockopt::linger, 0);
    peer.set(zmq::sockopt::routing_id, "honest-7");  // the same id, one connection after another
    peer.connect(server.endpoint);
    peer.send(zmq::buffer(std::string(text)), zmq::send_flags::dontwait);
    const auto got = server.receive(10s);
    ASSERT_TRUE(got);
    EXPECT_EQ(got->payload, text);
    EXPECT_EQ(got->routing_id, "honest-7");
    EXPECT_FALSE(got->connection.empty());
    names.push_back(got->connection);
    peer.close();
    // The ROUTER frees the routing id once it has seen the connection go (libzmq refuses a
    // duplicate while the first is connected).
    ASSERT_TRUE(eventually([&] { return server.zap->counters().connections_open == 0; }));
    EXPECT_FALSE(server.receive(100ms));
  }
  EXPECT_NE(names[0], names[1]);
  EXPECT_EQ(server.zap->counters().accepted, 2u);
}

TEST(ZapAuthenticator, TheConnectionPastThePerAddressLimitIsClosedAtOnce) {
  KeylessServer server({2, 0});
  zmq::context_t clients{1};
  std::vector<zmq::socket_t> peers;
  for (int i = 0; i < 3; ++i) {
    peers.emplace_back(clients, zmq::socket_type::dealer);
    peers.back().set(zmq::sockopt::linger, 0);
    peers.back().set(zmq::sockopt::reconnect_ivl, 60000);  // one attempt each
    peers.back().connect(server.endpoint);
    peers.back().send(zmq::buffer("peer " + std::to_string(i)), zmq::send_flags::dontwait);
    // One at a time, so that the third is the one past the limit.
    if (i < 2) {
      ASSERT_TRUE(
          eventually([&] { return server.zap->counters().connections_open == peers.size(); }));
    }
  }
  ASSERT_TRUE(eventually([&] { return server.zap->counters().connections_refused == 1; }));
  // Shut down as soon as the monitor reports it: usually before its handshake, on a loaded
  // machine sometimes just after, so its first message may arrive; the connection does not stay.
  ASSERT_TRUE(eventually([&] { return server.zap->counters().connections_open == 2; }));
  std::set<std::string> got;
  while (const auto m = server.receive(500ms)) got.insert(m->payload);
  EXPECT_TRUE(got.contains("peer 0") && got.contains("peer 1"));
}

}  // namespace
}  // namespace gripfarm::test
