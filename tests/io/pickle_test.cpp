// The pickle reader for PyTables attributes: protocols 0, 2 and 4 (bytes written by CPython's
// pickle.dumps of the same value), the refusals (code-building opcodes, truncation, memo
// misses, deep nesting), and every truncation and many single-byte changes of a real
// attribute, which must parse or throw FormatError, never crash or hang.
#include "io/pickle.hpp"

#include <gtest/gtest.h>

#include "quadmotion/error.hpp"

namespace quadmotion::io::detail {
namespace {

using K = PyValue::Kind;

// pickle.dumps([('a', 'é', 1, 2.5, None, True), {'k': -300}], protocol)
const std::string kP0("(lp0\n(Va\np1\nV\xe9\np2\nI1\nF2.5\nNI01\ntp3\na(dp4\nVk\np5\nI-300\nsa.");
const std::string kP2(
    "\x80\x02]q\x00((X\x01\x00\x00\x00"
    "aq\x01X\x02\x00\x00\x00\xc3\xa9q\x02K\x01G@\x04\x00\x00\x00\x00\x00\x00N\x88tq\x03}"
    "q\x04X\x01\x00\x00\x00kq\x05J\xd4\xfe\xff\xffse.",
    59);
const std::string kP4(
    "\x80\x04\x95*\x00\x00\x00\x00\x00\x00\x00]\x94((\x8c\x01"
    "a\x94\x8c\x02\xc3\xa9\x94K\x01G@\x04\x00\x00\x00\x00\x00\x00N\x88t\x94}"
    "\x94\x8c\x01k\x94J\xd4\xfe\xff\xffse.",
    53);

void expect_value(const PyValue& v) {
  ASSERT_EQ(v.kind, K::kList);
  ASSERT_EQ(v.items.size(), 2u);
  const PyValue& t = *v.items[0];
  ASSERT_EQ(t.kind, K::kTuple);
  ASSERT_EQ(t.items.size(), 6u);
  EXPECT_EQ(t.items[0]->s, "a");
  EXPECT_EQ(t.items[1]->s, "\xc3\xa9");  // UTF-8 of U+00E9
  EXPECT_EQ(t.items[2]->kind, K::kInt);
  EXPECT_EQ(t.items[2]->i, 1);
  EXPECT_EQ(t.items[3]->kind, K::kFloat);
  EXPECT_DOUBLE_EQ(t.items[3]->f, 2.5);
  EXPECT_EQ(t.items[4]->kind, K::kNone);
  EXPECT_EQ(t.items[5]->kind, K::kBool);
  EXPECT_EQ(t.items[5]->i, 1);
  const PyValue& d = *v.items[1];
  ASSERT_EQ(d.kind, K::kDict);
  ASSERT_EQ(d.items.size(), 2u);
  EXPECT_EQ(d.items[0]->s, "k");
  EXPECT_EQ(d.items[1]->i, -300);
}

TEST(Pickle, ProtocolsZeroTwoAndFourGiveTheSameValue) {
  ASSERT_EQ(kP2.size(), 59u);  // len(pickle.dumps(..., 2)) in CPython 3.11
  ASSERT_EQ(kP4.size(), 53u);
  expect_value(*unpickle(kP0, "p0"));
  expect_value(*unpickle(kP2, "p2"));
  expect_value(*unpickle(kP4, "p4"));
}

TEST(Pickle, MemoReferencesAreCopiesSoAListCannotContainItself) {
  // l = []; l.append(l) pickles as ']q\x00h\x00a.' (protocol 2 without the header).
  const auto v = unpickle(std::string("]q\x00"
                                      "h\x00"
                                      "a.",
                                      7),
                          "self");
  ASSERT_EQ(v->items.size(), 1u);
  EXPECT_NE(v->items[0].get(), v.get());
  EXPECT_TRUE(v->items[0]->items.empty());
}

TEST(Pickle, RefusesCodeTruncationMemoMissesAndDeepNesting) {
  auto error = [](const std::string& s) {
    try {
      unpickle(s, "attr");
    } catch (const FormatError& e) {
      return std::string(e.what());
    }
    return std::string("parsed");
  };
  EXPECT_NE(error("cos\nsystem\n(S'ls'\ntR.").find("unsupported pickle opcode 0x63"), std::string::npos);
  EXPECT_NE(error("(lp0\nI1\na").find("STOP"), std::string::npos);
  EXPECT_NE(error("g7\n.").find("memo entry 7 was never stored"), std::string::npos);
  EXPECT_NE(error("a.").find("stack underflow"), std::string::npos);
  EXPECT_NE(error("X\xff\xff\xff\x7f.").find("runs past the end"), std::string::npos);
  EXPECT_NE(error(std::string(100, '(') + std::string(100, 'l') + ".").find("nested deeper"),
            std::string::npos);
  EXPECT_NE(error("").find("STOP"), std::string::npos);
}

TEST(Pickle, EveryTruncationAndByteChangeParsesOrThrowsFormatError) {
  const std::string real =
      "(lp0\n(I1\n(lp1\n(Vlyphardcross\np2\nVnose\np3\nVx\np4\ntp5\na(g2\ng3\nVy\np6\ntp7\na(g2\ng3\n"
      "Vlikelihood\np8\ntp9\na(g2\nVpoll\np10\ng4\ntp11\natp12\na.";
  EXPECT_EQ(unpickle(real, "real")->items.size(), 1u);
  size_t parsed = 0, refused = 0;
  for (const std::string* s : {&real, &kP2, &kP4}) {
    for (size_t n = 0; n < s->size(); ++n) {
      try {
        unpickle(s->substr(0, n), "cut");
        ++parsed;
      } catch (const FormatError&) {
        ++refused;
      }
    }
    for (size_t i = 0; i < s->size(); ++i)
      for (int b : {0x00, 0x28, 0x2e, 0x61, 0x67, 0x68, 0x71, 0x74, 0x80, 0x8c, 0x94, 0xff}) {
        std::string m = *s;
        m[i] = static_cast<char>(b);
        try {
          unpickle(m, "flip");
          ++parsed;
        } catch (const FormatError&) {
          ++refused;
        }
      }
  }
  EXPECT_GT(refused, parsed);  // most damage is noticed
  EXPECT_GT(parsed, 0u);       // and harmless changes (another string byte) still parse
}

}  // namespace
}  // namespace quadmotion::io::detail
