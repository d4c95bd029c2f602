// What lcm-spy needs to show the project's messages, checked without a window
// (java.awt.headless): its classes link against the jars it is started with
// (lcm.jar, jchart2d.jar: a missing jchart2d is a NoClassDefFoundError at
// start), and its type database, which scans the class path as lcm-spy does,
// maps every fingerprint given as "<type> <fingerprint>" lines on stdin (the C
// side's, c_fingerprints) to that type. Exit 1 on any difference.
import java.io.BufferedReader;
import java.io.InputStreamReader;

public class SpyCheck {
    public static void main(String[] args) throws Exception {
        for (String name : new String[] {"lcm.spy.Spy", "lcm.spy.ChartData", "lcm.spy.ObjectPanel"}) {
            Class<?> c = Class.forName(name, false, SpyCheck.class.getClassLoader());
            c.getDeclaredFields(); // resolves the field and method types: jchart2d's
            c.getDeclaredMethods();
        }
        lcm.spy.LCMTypeDatabase db = new lcm.spy.LCMTypeDatabase();
        BufferedReader in = new BufferedReader(new InputStreamReader(System.in));
        int n = 0, bad = 0;
        for (String line; (line = in.readLine()) != null; ) {
            String[] f = line.trim().split(" ");
            Class<?> c = db.getClassByFingerprint(Long.parseLong(f[1]));
            n++;
            if (c == null || !c.getName().equals(f[0])) {
                System.out.println("SpyCheck: fingerprint of " + f[0] + " maps to " + (c == null ? "nothing" : c.getName()));
                bad++;
            }
        }
        System.out.println("SpyCheck: " + n + " types found by lcm-spy's type database, " + bad + " wrong");
        System.exit(bad == 0 && n > 0 ? 0 : 1);
    }
}
