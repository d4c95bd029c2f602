// Loads every generated LCM class of the project from the spy jar and prints
// "<type> <LCM_FINGERPRINT as signed decimal>", one line each, sorted; the
// test (mk/spy.mk) compares this with what the C side prints.
import java.lang.reflect.Field;
import java.util.TreeMap;

public class FingerprintCheck {
    public static void main(String[] args) throws Exception {
        TreeMap<String, Long> out = new TreeMap<>();
        for (String name : args) {
            Class<?> c = Class.forName(name);           // loads and initialises the class
            Object msg = c.getDeclaredConstructor().newInstance();
            if (!(msg instanceof lcm.lcm.LCMEncodable)) {
                throw new RuntimeException(name + " is not an LCMEncodable");
            }
            Field f = c.getField("LCM_FINGERPRINT");
            out.put(name, f.getLong(null));
        }
        for (var e : out.entrySet()) {
            System.out.println(e.getKey() + " " + e.getValue());
        }
    }
}
