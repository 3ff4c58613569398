#include "insp/common/keys.h"

#include <sys/stat.h>
#include <zmq.h>

#include <fstream>
#include <sstream>
#include <stdexcept>

namespace insp::keys {

bool IsZ85Key(const std::string& text) {
  uint8_t key[32];
  return text.size() == 40 && zmq_z85_decode(key, text.c_str()) != nullptr;
}

KeyPair NewKeyPair() {
  char pub[41], sec[41];
  if (zmq_curve_keypair(pub, sec) != 0)
    throw std::runtime_error("this libzmq has no CURVE support (zmq_curve_keypair failed)");
  return {pub, sec};
}

void WriteKeyPair(const KeyPair& keys, const std::string& base) {
  auto write = [](const std::string& path, const std::string& text, mode_t mode) {
    std::ofstream out(path, std::ios::trunc);
    if (!out) throw std::runtime_error("cannot write " + path);
    chmod(path.c_str(), mode);  // before the secret goes in
    out << text;
    if (!out.flush()) throw std::runtime_error("cannot write " + path);
  };
  write(base + ".key", "public " + keys.public_key + "\nsecret " + keys.secret_key + "\n", 0600);
  write(base + ".pub", "public " + keys.public_key + "\n", 0644);
}

KeyPair ReadKeyFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("key file '" + path + "' cannot be read");
  KeyPair keys;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    std::istringstream fields(line);
    std::string name, value;
    fields >> name >> value;
    if (name.empty() || name[0] == '#') continue;
    if ((name != "public" && name != "secret") || !IsZ85Key(value))
      throw std::invalid_argument(path + ":" + std::to_string(n) +
                                  ": expected 'public KEY' or 'secret KEY' (KEY: 40 Z85 chars)");
    (name == "public" ? keys.public_key : keys.secret_key) = value;
  }
  if (keys.public_key.empty())
    throw std::invalid_argument("key file '" + path + "' has no public key");
  return keys;
}

std::string PublicKeyFrom(const std::string& text) {
  return IsZ85Key(text) ? text : ReadKeyFile(text).public_key;
}

}  // namespace insp::keys
