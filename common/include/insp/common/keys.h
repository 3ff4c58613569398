// CURVE keys (ZeroMQ's CurveZMQ) for inspectord's tcp endpoint, in Z85 text (40 characters).
// A key pair lives in two files: NAME.key (public and secret, mode 0600) and NAME.pub (the
// public key alone, to hand to the other side):
//   public <Z85>
//   secret <Z85>        (NAME.key only)
#pragma once

#include <string>

namespace insp::keys {

struct KeyPair {
  std::string public_key, secret_key;  // Z85
};

/// A fresh key pair (zmq_curve_keypair). Throws std::runtime_error when libzmq has no CURVE.
KeyPair NewKeyPair();
/// Writes BASE.key and BASE.pub; throws std::runtime_error naming the file it cannot write.
void WriteKeyPair(const KeyPair& keys, const std::string& base);
/// Reads a .key or .pub file (the secret is empty for a .pub). Throws std::invalid_argument
/// naming the file and the line for a missing file or a malformed key.
KeyPair ReadKeyFile(const std::string& path);
/// `text` is a Z85 public key or the path of a key file holding one.
std::string PublicKeyFrom(const std::string& text);
/// A 40-character Z85 text that decodes to a 32-byte key.
bool IsZ85Key(const std::string& text);

}  // namespace insp::keys
