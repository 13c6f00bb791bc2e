// Progress bars, Activity and RunLog write to a FILE* given here, as a terminal or a log file.
#include "vdb_bake/util/progress.h"

#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "vdb_bake/util/run_log.h"

namespace vdb_bake {
namespace {

// A temporary FILE* whose contents can be read back.
class Capture {
public:
    Capture() : mFile(std::tmpfile()) {}
    ~Capture() { std::fclose(mFile); }
    std::FILE* file() { return mFile; }
    std::string text() {
        std::fflush(mFile);
        std::string s;
        std::rewind(mFile);
        char buf[4096];
        size_t n;
        while ((n = std::fread(buf, 1, sizeof buf, mFile)) > 0) s.append(buf, n);
        return s;
    }

private:
    std::FILE* mFile;
};

TEST(Progress, LogFileGetsALinePerTenthAndTheTotalTime) {
    Capture cap;
    {
        Progress p("photons", 1000, false, cap.file(), false, 0.0);
        for (uint64_t d = 1; d <= 1000; ++d) p.update(d);
        p.finish();
    }
    const std::string t = cap.text();
    for (int pct = 0; pct < 100; pct += 10)
        EXPECT_NE(t.find("photons: " + std::to_string(pct) + "% (ETA "), std::string::npos) << pct << "\n" << t;
    EXPECT_EQ(t.find("photons: 100%"), std::string::npos) << t;  // the last line says done
    EXPECT_NE(t.find("photons: done in "), std::string::npos) << t;
    EXPECT_EQ(std::count(t.begin(), t.end(), '\n'), 11);
    EXPECT_EQ(t.find('\r'), std::string::npos);
}

// A quick stage says nothing in a log file; the summary has its time.
TEST(Progress, LogFileGetsNothingFromAQuickStage) {
    Capture cap;
    {
        Progress p("voxelize", 10, false, cap.file(), false, 60.0);
        for (uint64_t d = 1; d <= 10; ++d) p.update(d);
        p.finish();
    }
    EXPECT_EQ(cap.text(), "");
}

TEST(Progress, TerminalGetsABarRedrawnInPlace) {
    Capture cap;
    {
        Progress p("render", 4, false, cap.file(), true);
        p.update(2);  // the first update may draw (200 ms since construction have not passed)
        p.finish();
    }
    const std::string t = cap.text();
    EXPECT_NE(t.find("\rrender [==============================] 100% "), std::string::npos) << t;
    EXPECT_EQ(t.back(), '\n');
}

TEST(Progress, QuietPrintsNothing) {
    Capture cap;
    {
        Progress p("photons", 10, true, cap.file(), true);
        p.update(5);
        p.finish();
        Activity a("write", true, cap.file(), true);
        a.finish();
    }
    EXPECT_EQ(cap.text(), "");
}

TEST(Activity, TerminalShowsElapsedTimeAndLogFileNothing) {
    Capture tty, log;
    {
        Activity a("write", false, tty.file(), true, 0.0);
        Activity b("write", false, log.file(), false);
        a.finish();
        b.finish();
    }
    EXPECT_NE(tty.text().find("\rwrite ... "), std::string::npos) << tty.text();
    EXPECT_NE(tty.text().find("\rwrite done in "), std::string::npos) << tty.text();
    EXPECT_EQ(log.text(), "");
    // A quick stage's line is erased.
    Capture quick;
    {
        Activity q("bvh", false, quick.file(), true, 60.0);
        q.finish();
    }
    EXPECT_EQ(quick.text().find("done"), std::string::npos) << quick.text();
    EXPECT_NE(quick.text().find("\r\033[K"), std::string::npos);
    // Unfinished (an exception unwinding): the line is erased, nothing claims success.
    Capture err;
    { Activity c("load", false, err.file(), true); }
    EXPECT_EQ(err.text().find("done"), std::string::npos) << err.text();
    EXPECT_NE(err.text().find("\r\033[K"), std::string::npos);
}

TEST(RunLog, VerbosePrintsDetailsAndStagesOthersDoNot) {
    Capture v, n;
    RunLog verbose(Verbosity::Verbose, v.file()), normal(Verbosity::Normal, n.file());
    for (RunLog* l : {&verbose, &normal}) {
        l->detail("threads: %d", 2);
        l->stage("voxelize", 1.25);
    }
    EXPECT_NE(v.text().find("vdb_bake: threads: 2\n"), std::string::npos) << v.text();
    EXPECT_NE(v.text().find("vdb_bake: stage voxelize: 1.250 s (RSS "), std::string::npos) << v.text();
    EXPECT_EQ(n.text(), "");
    ASSERT_EQ(normal.stages().size(), 1u);
    EXPECT_EQ(normal.stages()[0].first, "voxelize");
    EXPECT_TRUE(RunLog(Verbosity::Quiet).quiet());
}

}  // namespace
}  // namespace vdb_bake
